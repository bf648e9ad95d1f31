/* Writes the seed corpus of the bvh_file fuzz target (tests/fuzz/corpus/bvh_file/):
 * valid tree files over fuzz_bvh_file_mesh.h's mesh from each builder, collapsed or not,
 * optimized, plus one truncated, one with a bad checksum and one for another mesh. Each
 * file is the target's input: a mode byte (1: reseal the checksum, 0: as is), then the
 * file. The files are committed; rerun after a change to the layout or the mesh:
 *
 *     ninja -C build/dev make_bvh_file_corpus
 *     build/dev/tests/fuzz/make_bvh_file_corpus tests/fuzz/corpus/bvh_file */
#include "core/build.h"
#include "core/bvh_file.h"
#include "core/collapse.h"
#include "core/optimize.h"
#include "fuzz_bvh_file_mesh.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int write_input(const char *dir, const char *name, uint8_t mode, const void *buf,
                       size_t len) {
    char path[4096];
    (void)snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        fprintf(stderr, "make_bvh_file_corpus: cannot create %s\n", path);
        return 1;
    }
    int bad = fwrite(&mode, 1, 1, f) != 1 || fwrite(buf, 1, len, f) != len;
    bad |= fclose(f) != 0;
    if (bad) {
        fprintf(stderr, "make_bvh_file_corpus: cannot write %s\n", path);
    }
    return bad;
}

/* A tree by builder b, then collapsed (cap 4) and/or optimized; its file in *buf. */
static bo_status make_file(const mesh *m, bvh_builder b, bool collapse, bool optimize, void **buf,
                           size_t *len, bo_error *err) {
    bvh_build_config bc;
    bvh_build_config_defaults(&bc);
    bc.builder = b;
    bc.n_bins = 8;
    bvh_tree *t = NULL;
    bo_status st = bvh_build_mesh(m, &bc, &t, err);
    bvh_file_meta meta;
    bvh_file_meta_defaults(&meta);
    meta.builder = b;
    meta.n_bins = b == BVH_BUILDER_BINNED ? bc.n_bins : 0;
    if (st == BO_OK && optimize) {
        bvh_optimize_config oc;
        bvh_optimize_config_defaults(&oc);
        oc.max_batches = 4;
        st = bvh_optimize(t, &oc, NULL, NULL, err);
        meta.optimized = true;
    }
    if (st == BO_OK && collapse) {
        bvh_collapse_config cc;
        bvh_collapse_config_defaults(&cc);
        cc.max_leaf_size = 4;
        st = bvh_collapse(t, &cc, err);
        meta.collapsed = true;
        meta.max_leaf_size = cc.max_leaf_size;
    }
    if (st == BO_OK) {
        st = bvh_file_encode(t, m, &meta, buf, len, err);
    }
    bvh_destroy(t);
    return st;
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: make_bvh_file_corpus DIR\n");
        return 2;
    }
    const char *dir = argv[1];
    mesh *m = fuzz_bvh_file_mesh();
    if (m == NULL) {
        fprintf(stderr, "make_bvh_file_corpus: no mesh\n");
        return 1;
    }
    static const struct {
        const char *name;
        bvh_builder builder;
        bool collapse, optimize;
    } seeds[] = {
        {"median", BVH_BUILDER_MEDIAN, false, false},
        {"sweep", BVH_BUILDER_SWEEP, false, false},
        {"binned", BVH_BUILDER_BINNED, false, false},
        {"sweep_collapsed", BVH_BUILDER_SWEEP, true, false},
        {"binned_optimized", BVH_BUILDER_BINNED, false, true},
        {"median_optimized_collapsed", BVH_BUILDER_MEDIAN, true, true},
    };
    int bad = 0;
    for (size_t i = 0; i < sizeof seeds / sizeof seeds[0] && !bad; ++i) {
        void *buf = NULL;
        size_t len = 0;
        bo_error err;
        bo_error_clear(&err);
        if (make_file(m, seeds[i].builder, seeds[i].collapse, seeds[i].optimize, &buf, &len,
                      &err) != BO_OK) {
            fprintf(stderr, "make_bvh_file_corpus: %s: %s\n", seeds[i].name, err.message);
            bad = 1;
            break;
        }
        bad |= write_input(dir, seeds[i].name, 1, buf, len);
        if (i == 1) { /* the sweep tree, damaged three ways (decoded as they are) */
            bad |= write_input(dir, "sweep_truncated", 0, buf, len / 2);
            uint8_t *p = buf;
            p[len - 1] ^= 0x5Au;
            bad |= write_input(dir, "sweep_bad_checksum", 0, buf, len);
            p[len - 1] ^= 0x5Au;
            p[40] ^= 1u; /* the mesh hash: a tree for another mesh */
            bad |= write_input(dir, "sweep_other_mesh", 1, buf, len);
        }
        free(buf);
    }
    mesh_destroy(m);
    return bad;
}
