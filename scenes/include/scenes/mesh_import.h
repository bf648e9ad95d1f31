/* Triangle-mesh import from model files (OBJ, PLY, glTF and whatever else assimp reads),
 * optionally gzip-compressed ("bunny.obj.gz").
 *
 * Geometry is kept as the file has it: polygons are triangulated and node transforms are
 * applied, but vertices are never welded and degenerate (zero-area) or duplicate
 * triangles are never removed. Point and line primitives are skipped. All meshes of a
 * file are concatenated, in assimp's mesh order, into one mesh.
 *
 * Things to know about the result (assimp 5.2 behaviour, pinned by the unit tests):
 * - Vertex counts are assimp's, not the file's: the OBJ reader emits one vertex per face
 *   corner (3 per triangle), so "bunny.obj" with 1839 `v` lines gives 11022 vertices. The
 *   triangles themselves are the file's, in file order.
 * - Text coordinates go through assimp's fast_atof, which is not correctly rounded: up to
 *   7% of OBJ / ASCII PLY coordinates come out 1 ulp away from strtof's value.
 * - "nan" and "inf" tokens, and numbers beyond float range such as 1e39, become NaN or
 *   infinity, and the import then fails naming the (imported) vertex index.
 *
 * Not thread-safe: assimp's C API keeps its last error message in a process-wide string.
 */
#ifndef SCENES_MESH_IMPORT_H
#define SCENES_MESH_IMPORT_H

#include "core/mesh.h"
#include "core/status.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct scene_mesh_import_options {
    /* Cap, in bytes, on the file's size and on the decompressed size of a .gz file.
     * Exceeding it fails with BO_ERR_LIMIT. Default 2 GiB. */
    uint64_t max_bytes;
} scene_mesh_import_options;

/* max_bytes = 2 GiB. */
void scene_mesh_import_options_defaults(scene_mesh_import_options *opt);

/* Reads the model file at `path` into a new mesh (*out, owned by the caller, released
 * with mesh_destroy). A name ending in ".gz" is gunzipped in memory first and the
 * extension before ".gz" picks the reader; any other file is handed to assimp by path,
 * so side files (OBJ materials, glTF buffers) resolve next to it. opt NULL means defaults.
 *
 * Every error message starts with the path. Fails with
 * - BO_ERR_IO: the file cannot be opened or read (with strerror's text);
 * - BO_ERR_LIMIT: the file or its decompressed content exceeds opt->max_bytes, or the
 *   mesh would exceed 2^32-1 vertices or triangles;
 * - BO_ERR_PARSE: assimp rejects the file (with assimp's message), a .gz file is not
 *   valid gzip, or a face refers to a vertex the mesh does not have;
 * - BO_ERR_INVALID_ARG: "PATH: no triangles" (an empty file, or one assimp reads but that
 *   holds only vertices, points and lines, or nothing it recognizes: assimp's OBJ reader
 *   accepts arbitrary text as an empty scene), or a NaN/infinite coordinate ("PATH:
 *   vertex 7 has a non-finite coordinate ...");
 * - BO_ERR_NOMEM.
 * On failure *out is NULL. */
bo_status scene_mesh_import_file(const char *path, const scene_mesh_import_options *opt,
                                 mesh **out /* out */, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
