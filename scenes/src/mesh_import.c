/* Mesh import through assimp's C API. This is the only file in the tree that includes
 * assimp headers; it turns an aiScene into one core mesh.
 *
 * Observed assimp 5.2 behaviour this file relies on or works around:
 * - aiImportFileFromMemory() with a zero length trips an ai_assert that aborts the
 *   process (Debian builds keep assertions), so empty inputs never reach assimp.
 * - The OBJ and ASCII PLY readers parse numbers with fast_atof: "nan", "inf" and
 *   "infinity" become NaN / +-inf, and 1e39 overflows float to inf. mesh_create then
 *   rejects them by vertex index; nothing turns them into finite values. Results are not
 *   always correctly rounded: on the shared scenes 0.01% to 7% of the distinct
 *   coordinates come out 1 ulp away from strtof's value (never more than 1 ulp).
 * - The OBJ reader writes one vertex per face corner, so vertex indices in messages are
 *   those of the imported mesh, not the file's `v` line numbers.
 * - The OBJ reader accepts arbitrary text as an empty scene. */
#include "scenes/mesh_import.h"

#include "gz_read.h"

#include <assimp/cimport.h>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <ctype.h>
#include <inttypes.h>
#include <limits.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_MAX_BYTES (UINT64_C(2) << 30)

/* Triangulate splits polygons, at import. PreTransformVertices bakes node transforms
 * into the vertices (and instantiates meshes referenced by several nodes); it runs as a
 * second pass once the scene is known to hold triangles, because on a scene whose meshes
 * have no faces it fails with a misleading "all meshes are orphaned". Deliberately
 * absent: JoinIdenticalVertices (welding), FindDegenerates and FindInvalidData (they drop
 * or alter triangles), SortByPType (points and lines are skipped here), and
 * ValidateDataStructure (indices are checked here, with the path in the message). */
static const unsigned int import_flags = aiProcess_Triangulate;
static const unsigned int transform_flags = aiProcess_PreTransformVertices;

void scene_mesh_import_options_defaults(scene_mesh_import_options *opt) {
    opt->max_bytes = DEFAULT_MAX_BYTES;
}

/* True when `s` ends with `suffix`, ignoring ASCII case. */
static bool ends_with_nocase(const char *s, const char *suffix) {
    size_t n = strlen(s), k = strlen(suffix);
    if (k > n) {
        return false;
    }
    for (size_t i = 0; i < k; ++i) {
        if (tolower((unsigned char)s[n - k + i]) != tolower((unsigned char)suffix[i])) {
            return false;
        }
    }
    return true;
}

/* The extension before ".gz" in `path` ("obj" for "dir/bunny.obj.gz"), or "" when the
 * name has none; assimp then guesses the format from the content. */
static void inner_extension(const char *path, char *hint, size_t hint_size) {
    size_t n = strlen(path) - 3; /* without ".gz" */
    size_t dot = n;
    for (size_t i = n; i > 0; --i) {
        char c = path[i - 1];
        if (c == '/' || c == '\\') {
            break;
        }
        if (c == '.') {
            dot = i - 1;
            break;
        }
    }
    size_t len = dot < n ? n - dot - 1 : 0;
    if (len >= hint_size) {
        len = 0; /* not a plausible extension */
    }
    memcpy(hint, path + dot + 1, len);
    hint[len] = '\0';
}

static struct aiPropertyStore *import_properties(void) {
    struct aiPropertyStore *props = aiCreatePropertyStore();
    if (props) {
        /* Some readers invent a skeleton mesh for bone-only files: not geometry. */
        aiSetImportPropertyInteger(props, AI_CONFIG_IMPORT_NO_SKELETON_MESHES, 1);
    }
    return props;
}

static bo_status assimp_error(bo_error *err, const char *path) {
    const char *msg = aiGetErrorString();
    return bo_error_set(err, BO_ERR_PARSE, "%s: %s", path,
                        msg && *msg ? msg : "assimp could not read the file");
}

static uint32_t mesh_triangle_count(const struct aiMesh *am) {
    uint32_t n = 0;
    for (unsigned int f = 0; f < am->mNumFaces; ++f) {
        n += am->mFaces[f].mNumIndices == 3;
    }
    return n;
}

/* Fails with "PATH: no triangles" unless some mesh of sc has a triangle. */
static bo_status require_triangles(const struct aiScene *sc, const char *path, bo_error *err) {
    uint64_t n_skipped = 0;
    for (unsigned int m = 0; m < sc->mNumMeshes; ++m) {
        const struct aiMesh *am = sc->mMeshes[m];
        uint32_t tris = mesh_triangle_count(am);
        if (tris) {
            return BO_OK;
        }
        n_skipped += am->mNumFaces;
    }
    if (n_skipped) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "%s: no triangles (%" PRIu64 " point/line primitives skipped)", path,
                            n_skipped);
    }
    return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: no triangles", path);
}

/* Sizes of the concatenated mesh: meshes without triangles contribute nothing. */
static bo_status scene_counts(const struct aiScene *sc, const char *path, uint32_t *n_vertices,
                              uint32_t *n_triangles, bo_error *err) {
    bo_status st = require_triangles(sc, path, err);
    if (st != BO_OK) {
        return st;
    }
    uint64_t nv = 0, nt = 0;
    for (unsigned int m = 0; m < sc->mNumMeshes; ++m) {
        const struct aiMesh *am = sc->mMeshes[m];
        uint32_t tris = mesh_triangle_count(am);
        if (tris == 0) {
            continue;
        }
        if (!am->mVertices && am->mNumVertices) {
            return bo_error_set(err, BO_ERR_PARSE, "%s: mesh %u has no vertex positions", path, m);
        }
        nv += am->mNumVertices;
        nt += tris;
    }
    if (nv > UINT32_MAX || nt > UINT32_MAX) {
        return bo_error_set(err, BO_ERR_LIMIT,
                            "%s: %" PRIu64 " vertices and %" PRIu64
                            " triangles, more than a mesh can hold (2^32-1)",
                            path, nv, nt);
    }
    *n_vertices = (uint32_t)nv;
    *n_triangles = (uint32_t)nt;
    return BO_OK;
}

/* Concatenates the triangles of every mesh of sc (vertices appended, indices offset). */
static bo_status scene_to_mesh(const struct aiScene *sc, const char *path, mesh **out,
                               bo_error *err) {
    uint32_t n_vertices = 0, n_triangles = 0;
    bo_status st = scene_counts(sc, path, &n_vertices, &n_triangles, err);
    if (st != BO_OK) {
        return st;
    }
    float *positions = malloc(sizeof(float) * 3 * ((size_t)n_vertices + 1));
    uint32_t *indices = malloc(sizeof(uint32_t) * 3 * ((size_t)n_triangles + 1));
    if (!positions || !indices) {
        st = bo_error_set(err, BO_ERR_NOMEM, "%s: cannot allocate %u vertices, %u triangles", path,
                          n_vertices, n_triangles);
        goto done;
    }
    size_t v_out = 0, t_out = 0;
    for (unsigned int m = 0; m < sc->mNumMeshes; ++m) {
        const struct aiMesh *am = sc->mMeshes[m];
        if (mesh_triangle_count(am) == 0) {
            continue;
        }
        uint32_t base = (uint32_t)v_out;
        for (unsigned int v = 0; v < am->mNumVertices; ++v, ++v_out) {
            positions[3 * v_out + 0] = (float)am->mVertices[v].x;
            positions[3 * v_out + 1] = (float)am->mVertices[v].y;
            positions[3 * v_out + 2] = (float)am->mVertices[v].z;
        }
        for (unsigned int f = 0; f < am->mNumFaces; ++f) {
            const struct aiFace *face = &am->mFaces[f];
            if (face->mNumIndices != 3) {
                continue; /* a point or a line */
            }
            for (int k = 0; k < 3; ++k) {
                unsigned int ix = face->mIndices[k];
                if (ix >= am->mNumVertices) {
                    st = bo_error_set(err, BO_ERR_PARSE,
                                      "%s: mesh %u face %u uses vertex %u but the mesh has %u "
                                      "vertices",
                                      path, m, f, ix, am->mNumVertices);
                    goto done;
                }
                indices[3 * t_out + (size_t)k] = base + (uint32_t)ix;
            }
            ++t_out;
        }
    }
    st = mesh_create(positions, n_vertices, indices, n_triangles, out, err);
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: ", path);
    }
done:
    free(indices);
    free(positions);
    return st;
}

/* Applies the node transforms to an imported scene and converts it. On an assimp
 * failure *sc is already released and set to NULL. */
static bo_status finish_scene(const struct aiScene **sc, const char *path, mesh **out,
                              bo_error *err) {
    bo_status st = require_triangles(*sc, path, err);
    if (st != BO_OK) {
        return st;
    }
    *sc = aiApplyPostProcessing(*sc, transform_flags);
    if (!*sc) {
        return assimp_error(err, path);
    }
    return scene_to_mesh(*sc, path, out, err);
}

/* Imports a gzip file: decompressed in memory, format picked by the inner extension. */
static bo_status import_gz(const char *path, uint64_t max_bytes, mesh **out, bo_error *err) {
    unsigned char *data = NULL;
    size_t n_bytes = 0;
    struct aiPropertyStore *props = NULL;
    const struct aiScene *sc = NULL;
    bo_status st = scene__gz_read_file(path, max_bytes, &data, &n_bytes, err);
    if (st != BO_OK) {
        goto done;
    }
    if (n_bytes == 0) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "%s: no triangles (empty file)", path);
        goto done;
    }
    if (n_bytes > UINT_MAX) {
        st = bo_error_set(err, BO_ERR_LIMIT,
                          "%s: %zu decompressed bytes, more than assimp reads from memory (%u)",
                          path, n_bytes, UINT_MAX);
        goto done;
    }
    char hint[16];
    inner_extension(path, hint, sizeof hint);
    props = import_properties();
    if (!props) {
        st = bo_error_set(err, BO_ERR_NOMEM, "%s: cannot create an assimp property store", path);
        goto done;
    }
    sc = aiImportFileFromMemoryWithProperties((const char *)data, (unsigned int)n_bytes,
                                              import_flags, hint, props);
    if (!sc) {
        st = assimp_error(err, path);
        goto done;
    }
    st = finish_scene(&sc, path, out, err);
done:
    aiReleaseImport(sc);
    aiReleasePropertyStore(props);
    free(data);
    return st;
}

/* Imports a plain file by path, so that assimp finds side files next to it. */
static bo_status import_plain(const char *path, uint64_t max_bytes, mesh **out, bo_error *err) {
    uint64_t size = 0;
    bo_status st = scene__file_probe(path, &size, err);
    if (st != BO_OK) {
        return st;
    }
    if (size > max_bytes) {
        return bo_error_set(err, BO_ERR_LIMIT,
                            "%s: file is %" PRIu64 " bytes, more than the limit of %" PRIu64
                            " bytes",
                            path, size, max_bytes);
    }
    if (size == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: no triangles (empty file)", path);
    }
    struct aiPropertyStore *props = import_properties();
    if (!props) {
        return bo_error_set(err, BO_ERR_NOMEM, "%s: cannot create an assimp property store", path);
    }
    const struct aiScene *sc = aiImportFileExWithProperties(path, import_flags, NULL, props);
    if (!sc) {
        st = assimp_error(err, path);
    } else {
        st = finish_scene(&sc, path, out, err);
    }
    aiReleaseImport(sc);
    aiReleasePropertyStore(props);
    return st;
}

bo_status scene_mesh_import_file(const char *path, const scene_mesh_import_options *opt, mesh **out,
                                 bo_error *err) {
    *out = NULL;
    if (!path || !*path) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "scene_mesh_import_file: empty path");
    }
    scene_mesh_import_options defaults;
    if (!opt) {
        scene_mesh_import_options_defaults(&defaults);
        opt = &defaults;
    }
    /* Errors are built in a local error so that the path prefix lands on this call's
     * error only, never on one the caller's err already held (first error wins). */
    bo_error local;
    bo_error_clear(&local);
    bo_status st = ends_with_nocase(path, ".gz") ? import_gz(path, opt->max_bytes, out, &local)
                                                 : import_plain(path, opt->max_bytes, out, &local);
    if (st != BO_OK && err && err->status == BO_OK) {
        *err = local;
    }
    return st;
}
