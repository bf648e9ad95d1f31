/* Tree files on disk: core/bvh_file.h's format (layout, checks and a decode example are
 * documented there), read whole and written atomically (temp file, fsync, rename, fsync
 * of the folder), so a reader sees the old file or the whole new one.
 *
 * Usage: reading a tree back for the mesh it was built over:
 *
 *     bvh_tree *tree = NULL;
 *     bvh_file_info info;
 *     bo_error err;
 *     bo_error_clear(&err);
 *     if (job_bvh_read_file("tree.bvh", m, &tree, &info, &err) != BO_OK) {
 *         fprintf(stderr, "%s\n", err.message); // "tree.bvh: checksum mismatch: ..."
 *     } else {
 *         ... trace with tree (core/raycast.h) ...
 *         bvh_destroy(tree);
 *     }
 *
 * From the command line: `bvhopt build scene.pov -o tree.bvh`, then
 * `bvhopt render scene.pov --bvh tree.bvh -o out.exr`. */
#ifndef JOBS_BVH_IO_H
#define JOBS_BVH_IO_H

#include "core/bvh.h"
#include "core/bvh_file.h"
#include "core/mesh.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The largest tree file read (6 GiB, a tree over about 75 million triangles at 84 bytes
 * each): a bigger file is refused before any of it is allocated. */
#define JOB_BVH_FILE_MAX_BYTES ((uint64_t)6 << 30)

/* bvh_file_encode(tree, m, meta) written to path atomically. An encoder error is prefixed
 * with the path; a write error names the temp file, the step and errno's text (BO_ERR_IO,
 * file_atomic.h), and path is left as it was. */
bo_status job_bvh_write_file(const char *path, const bvh_tree *tree, const mesh *m,
                             const bvh_file_meta *meta, bo_error *err);

/* Reads path whole and bvh_file_decode's it for m: *out is the tree (caller destroys),
 * *info its header (info may be NULL). Errors are prefixed with the path: BO_ERR_IO for
 * a file that cannot be read, BO_ERR_LIMIT beyond JOB_BVH_FILE_MAX_BYTES, and the
 * decoder's BO_ERR_PARSE (truncated, bad magic, wrong version or byte order, checksum,
 * links, not a tree) or BO_ERR_CONFLICT (another mesh). On failure *out is NULL. */
bo_status job_bvh_read_file(const char *path, const mesh *m, bvh_tree **out /* out */,
                            bvh_file_info *info /* out */, bo_error *err);

/* Reads path whole and checks it with bvh_file_read_info (everything but the mesh: magic,
 * byte order, version, size, checksum, header): for a look at the header before the mesh
 * is loaded. Errors as job_bvh_read_file's. */
bo_status job_bvh_read_file_info(const char *path, bvh_file_info *info /* out */, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
