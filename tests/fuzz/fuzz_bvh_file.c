/* Fuzz target: bvh_file_decode (core/bvh_file.h) on arbitrary bytes, against the fixed
 * 24-triangle mesh of fuzz_bvh_file_mesh.h.
 *
 * Input: one mode byte, then the file. Mode bit 0 set: the target first overwrites the
 * file's last 4 bytes with the CRC-32 of the rest ("reseal"), so that mutations get past
 * the checksum to the header, node and tree checks; clear: the bytes are decoded as they
 * are (the checksum check itself is fuzzed).
 *
 * Invariants: decoding never crashes or reads out of bounds (ASan); a failure is
 * BO_ERR_PARSE or BO_ERR_CONFLICT (another mesh's fingerprint) with a message and no
 * tree; a success gives a tree that bvh_validate_mesh accepts, at most BVH_FILE_MAX_DEPTH
 * deep, whose bvh_file_read_info agrees, and that re-encodes with the file's own meta to
 * the same bytes, except the stored SAH cost (the decoder accepts it to 1e-9 relative;
 * the encoder writes the tree's own) and so the checksum. */
#include "core/bvh_file.h"
#include "fuzz_bvh_file_mesh.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define OFF_SAH_COST 88u /* the header's f64 SAH cost (core/bvh_file.h layout) */

static void must(int cond) {
    if (!cond) {
        abort(); /* a crash is what the fuzzer reports */
    }
}

static void put_u32(uint8_t *p, uint32_t v) {
    for (int k = 0; k < 4; ++k) {
        p[k] = (uint8_t)(v >> (8 * k));
    }
}

/* The re-encoded file equals buf outside the cost and the checksum; the costs agree. */
static void check_same_file(const uint8_t *buf, size_t len, const uint8_t *again, size_t len2) {
    must(len2 == len && len >= BVH_FILE_HEADER_SIZE + 4);
    must(memcmp(buf, again, OFF_SAH_COST) == 0);
    must(memcmp(buf + BVH_FILE_HEADER_SIZE, again + BVH_FILE_HEADER_SIZE,
                len - BVH_FILE_HEADER_SIZE - 4) == 0);
    double stored, computed;
    memcpy(&stored, buf + OFF_SAH_COST, sizeof stored); /* little-endian host */
    memcpy(&computed, again + OFF_SAH_COST, sizeof computed);
    must(fabs(stored - computed) <= 1e-9 * fmax(fabs(stored), fabs(computed)));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size < 1) {
        return 0;
    }
    uint8_t mode = data[0];
    size_t len = size - 1;
    /* A copy of exactly len bytes, so that ASan sees any read past the file's end. */
    uint8_t *buf = malloc(len ? len : 1);
    mesh *m = fuzz_bvh_file_mesh();
    must(buf != NULL && m != NULL);
    memcpy(buf, data + 1, len);
    if ((mode & 1u) && len >= 4) {
        put_u32(buf + len - 4, bvh_file_crc32(buf, len - 4));
    }
    bvh_tree *t = (bvh_tree *)&t; /* must come back NULL on failure */
    bvh_file_info info;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = bvh_file_decode(buf, len, m, &t, &info, &err);
    if (st != BO_OK) {
        must(st == BO_ERR_PARSE || st == BO_ERR_CONFLICT);
        must(t == NULL && err.status == st && err.message[0] != '\0');
    } else {
        must(t != NULL);
        must(bvh_validate_mesh(t, m, NULL) == BO_OK);
        bvh_stats stats;
        bvh_stats_compute(t, &stats);
        must(stats.depth <= BVH_FILE_MAX_DEPTH);
        must(stats.max_leaf_size <= info.meta.max_leaf_size);
        bvh_file_info again_info;
        must(bvh_file_read_info(buf, len, &again_info, NULL) == BO_OK);
        must(again_info.n_nodes == bvh_n_nodes(t) && again_info.root == bvh_root(t));
        void *again = NULL;
        size_t len2 = 0;
        must(bvh_file_encode(t, m, &info.meta, &again, &len2, NULL) == BO_OK);
        check_same_file(buf, len, again, len2);
        free(again);
        bvh_destroy(t);
    }
    mesh_destroy(m);
    free(buf);
    return 0;
}
