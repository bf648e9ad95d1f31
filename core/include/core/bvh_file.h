/* The tree as a file: a versioned, checksummed binary form of one bvh_tree over one mesh,
 * encoded to and decoded from a memory buffer. Core does no file I/O: jobs/bvh_io.h reads
 * and writes the files (atomically), and the bvhopt command line uses it
 * (`bvhopt build FILE -o tree.bvh`, `optimize --start tree.bvh`, `render --bvh tree.bvh`).
 *
 * Layout, version 1. Every integer and float is little-endian whatever the host; offsets
 * and sizes are in bytes.
 *
 *   header (96 bytes)
 *     0   8  magic        89 42 56 48 0D 0A 1A 0A  (0x89 "BVH" CR LF ^Z LF, like PNG's: a
 *                         7-bit or text-mode transfer that mangles bytes breaks it)
 *     8   4  byte order   u32 0x0A0B0C0D, stored as 0D 0C 0B 0A; a file that reads
 *                         0x0D0C0B0A was written big-endian and is refused
 *    12   4  version      u32 1
 *    16   8  file size    u64, the whole file including the trailing checksum
 *    24   4  header size  u32 96
 *    28   4  flags        u32: bit 0 = leaves SAH-collapsed, bit 1 = optimized; the
 *                         other bits are 0
 *    32   4  n_triangles  u32, the mesh's triangle count (>= 1)      } the mesh
 *    36   4  n_vertices   u32, the mesh's vertex count               } fingerprint
 *    40   8  mesh hash    u64, bvh_file_mesh_hash of the mesh        }
 *    48   4  n_nodes      u32, 1 .. 2 * n_triangles - 1
 *    52   4  n_entries    u32, leaf-index entries, = n_triangles
 *    56   4  root         u32, < n_nodes
 *    60   4  builder      u32: 0 median, 1 sweep, 2 binned (bvh_builder),
 *                         0xFFFFFFFF unknown
 *    64   4  n_bins       u32, 2..256 for binned, else 0
 *    68   4  max_leaf     u32: 1 without collapse; the collapse's cap with it
 *    72   8  C_T          f64 (IEEE 754 binary64), > 0       } the SAH cost and the
 *    80   8  C_I          f64, > 0                           } constants it is taken
 *    88   8  SAH cost     f64, bvh_cost_sah(tree, C_T, C_I)  } with
 *   nodes (n_nodes records of 40 bytes, in the tree's own node order: ids are indices)
 *     0  24  box          f32 min x, y, z, then max x, y, z (the tree's own float bounds,
 *                         bit for bit)
 *    24   4  parent       u32 node id; 0xFFFFFFFF for the root only
 *    28   4  n_prims      u32: 0 for an inner node, else the leaf's triangle count
 *    32   4  a            inner: child 0's id; leaf: its first leaf-index entry
 *    36   4  b            inner: child 1's id; leaf: 0
 *   leaf-index entries (n_entries u32 triangle ids: leaf i holds entries a .. a+n_prims-1)
 *   checksum (4 bytes): u32 CRC-32 (IEEE 802.3, as zlib's crc32) of every byte before it
 *
 * Depth: the tree is at most BVH_FILE_MAX_DEPTH (16384) edges from the root to any leaf;
 * the encoder refuses a deeper tree and the decoder a deeper file. Without a cap a
 * hand-made file could be a chain as deep as its triangle count, and the ray sample's
 * tree walk (core/src/ray_sample_trace.c walk_from) nests one C call per 256 levels, each
 * 3248 bytes of stack (gcc 12 -O2, x86-64: its prologue in `objdump -d`), so 650k levels
 * overflow an 8 MB stack. At the cap it nests at most 65 calls (211 KB), far inside even
 * a 2 MB thread stack; the other traversals (flattening, the raycaster's stacks,
 * collapse, optimizer) size their stacks on the heap. The builders stop at 128 levels
 * (BVH__BUILD_MAX_DEPTH); the optimizer has no cap of its own, so only an optimized tree
 * (on a pathological mesh, such as nested boxes) can reach this one.
 *
 * Boxes are float because the in-memory tree's boxes are (core/aabb.h): they bound the
 * float32 vertices exactly, so float stores them without loss and a read tree is the
 * written one bit for bit; double would double the node records and add nothing. Costs
 * are double as everywhere in core. The primitive boxes are not stored: they are the
 * mesh's triangle boxes, recomputed when reading.
 *
 * The mesh hash is 64-bit FNV-1a over, in order: n_vertices and n_triangles (u32 each),
 * the positions (3 f32 bit patterns per vertex) and the indices (3 u32 per triangle),
 * every value as its 4 little-endian bytes. A tree is refused for a mesh whose counts or
 * hash differ (BO_ERR_CONFLICT): its triangle ids would name other triangles.
 *
 * Usage: reading a tree back (error handling shortened):
 *
 *     // buf, len: the file's bytes (jobs/bvh_io.h job_bvh_read_file reads and decodes)
 *     bvh_tree *tree = NULL;
 *     bvh_file_info info;
 *     bo_error err;
 *     bo_error_clear(&err);
 *     if (bvh_file_decode(buf, len, m, &tree, &info, &err) != BO_OK) {
 *         fprintf(stderr, "tree.bvh: %s\n", err.message);  // e.g. checksum mismatch
 *     } else {
 *         printf("%u nodes, SAH cost %g (C_T %g, C_I %g)\n", bvh_n_nodes(tree),
 *                info.sah_cost, info.meta.cost.ct, info.meta.cost.ci);
 *         bvh_destroy(tree);
 *     }
 *
 * and writing one:
 *
 *     bvh_file_meta meta;
 *     bvh_file_meta_defaults(&meta);
 *     meta.builder = BVH_BUILDER_SWEEP;
 *     void *buf = NULL;
 *     size_t len = 0;
 *     if (bvh_file_encode(tree, m, &meta, &buf, &len, &err) == BO_OK) {
 *         ... write len bytes of buf ...
 *         free(buf);
 *     } */
#ifndef CORE_BVH_FILE_H
#define CORE_BVH_FILE_H

#include "core/bvh.h"
#include "core/cost.h"
#include "core/mesh.h"
#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define BVH_FILE_VERSION         1u
#define BVH_FILE_HEADER_SIZE     96u
#define BVH_FILE_NODE_SIZE       40u
#define BVH_FILE_BUILDER_UNKNOWN UINT32_MAX
#define BVH_FILE_FLAG_COLLAPSED  1u
#define BVH_FILE_FLAG_OPTIMIZED  2u
/* Most edges on a root-to-leaf path of a stored tree (see "Depth" above). */
#define BVH_FILE_MAX_DEPTH 16384u

/* What the file says about how the tree was made, besides the tree itself. */
typedef struct bvh_file_meta {
    uint32_t builder;       /* a bvh_builder value, or BVH_FILE_BUILDER_UNKNOWN */
    uint32_t n_bins;        /* binned builder only; else written as 0 */
    bvh_cost_params cost;   /* the constants of the stored SAH cost */
    bool collapsed;         /* the leaves were SAH-collapsed (bvh_collapse) */
    uint32_t max_leaf_size; /* the collapse's cap; 1 (and one triangle per leaf) without */
    bool optimized;         /* the tree went through bvh_optimize */
} bvh_file_meta;

/* Builder unknown, no bins, bvh_cost_params_defaults, no collapse (max_leaf_size 1),
 * not optimized. */
void bvh_file_meta_defaults(bvh_file_meta *meta);

/* The header of a file that passed the checks of bvh_file_read_info. */
typedef struct bvh_file_info {
    bvh_file_meta meta;
    uint32_t version;
    uint64_t file_size;
    uint32_t n_triangles, n_vertices;
    uint64_t mesh_hash;
    uint32_t n_nodes, n_entries, root;
    double sah_cost; /* as stored; bvh_file_decode checks it against the tree */
} bvh_file_info;

/* Encodes tree, built over m (its primitive i is m's triangle i), into a new buffer
 * (*buf malloc'd, caller frees with free(); *len bytes). The tree is checked first with
 * bvh_validate_mesh, so a file that cannot be read back is never made. meta NULL means
 * bvh_file_meta_defaults; meta->collapsed false needs one triangle per leaf. The SAH cost
 * is computed here with meta->cost. Fails with BO_ERR_INVALID_ARG for a tree of another
 * mesh, an invalid tree or bad meta (naming it), BO_ERR_LIMIT for a tree deeper than
 * BVH_FILE_MAX_DEPTH (naming a node past it), BO_ERR_NOMEM. On failure *buf is NULL. */
bo_status bvh_file_encode(const bvh_tree *tree, const mesh *m, const bvh_file_meta *meta,
                          void **buf /* out */, size_t *len /* out */, bo_error *err);

/* Checks what can be checked without the mesh: magic, byte order, version, size (a
 * shorter buffer is "truncated"), checksum, header fields; fills *info. Every failure is
 * BO_ERR_PARSE with a message saying which check failed and the values ("truncated: 100
 * of 1084 bytes"); never reads outside buf[0, len). */
bo_status bvh_file_read_info(const void *buf, size_t len, bvh_file_info *info /* out */,
                             bo_error *err);

/* bvh_file_read_info, then: the mesh fingerprint against m (BO_ERR_CONFLICT on a
 * mismatch, with both), every node link and leaf range in range, the node graph a tree
 * from the root (each node reached once, parent links matching), every triangle in
 * exactly one leaf, leaf sizes within the leaf policy, the boxes those of m's triangles
 * (bvh_validate_mesh), the depth at most BVH_FILE_MAX_DEPTH ("tree too deep") and the
 * stored SAH cost the tree's (to 1e-9, relative: another build's rounding may differ in
 * the last bits). Each is BO_ERR_PARSE naming the node.
 * On success *out is the tree (caller destroys; it does not borrow m or buf), with the
 * same node ids, leaf entries and bounds as the encoded one. info may be NULL. On
 * failure *out is NULL. */
bo_status bvh_file_decode(const void *buf, size_t len, const mesh *m, bvh_tree **out /* out */,
                          bvh_file_info *info /* out */, bo_error *err);

/* The mesh hash of the header (see above). */
uint64_t bvh_file_mesh_hash(const mesh *m);

/* CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320, as zlib's crc32) of data. */
uint32_t bvh_file_crc32(const void *data, size_t len);

#ifdef __cplusplus
}
#endif

#endif
