/* Mesh import: OBJ, PLY, glTF and .gz files written to a temporary folder, and every
 * error path (missing, unreadable, garbage, empty, non-finite, over the size cap). */
#include "check.h"
#include "core/mesh.h"
#include "scenes/mesh_import.h"

#include <errno.h>
#include <stdbool.h>
#include <stdlib.h>
#include <zlib.h>

/* ---- temporary files ------------------------------------------------------------------ */

#define MAX_TMP_FILES 64

static char tmp_dir[256];
static char tmp_files[MAX_TMP_FILES][512];
static int n_tmp_files;

/* The path of `name` inside the temp folder, remembered for removal at exit. */
static const char *tmp_path(const char *name) {
    if (n_tmp_files == MAX_TMP_FILES) {
        fprintf(stderr, "test: too many temp files\n");
        exit(2);
    }
    char *p = tmp_files[n_tmp_files++];
    snprintf(p, sizeof tmp_files[0], "%s/%s", tmp_dir, name);
    return p;
}

static const char *write_bytes(const char *name, const void *data, size_t n) {
    const char *path = tmp_path(name);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (f) {
        CHECK_EQ(fwrite(data, 1, n, f), n);
        CHECK_EQ(fclose(f), 0);
    }
    return path;
}

static const char *write_text(const char *name, const char *text) {
    return write_bytes(name, text, strlen(text));
}

static const char *write_gz(const char *name, const char *text) {
    const char *path = tmp_path(name);
    gzFile g = gzopen(path, "wb");
    CHECK(g != NULL);
    if (g) {
        unsigned len = (unsigned)strlen(text);
        if (len) {
            CHECK_EQ(gzwrite(g, text, len), (int)len);
        }
        CHECK_EQ(gzclose(g), Z_OK);
    }
    return path;
}

static long file_size(const char *path) {
    FILE *f = fopen(path, "rb");
    long n = -1;
    if (f && fseek(f, 0, SEEK_END) == 0) {
        n = ftell(f);
    }
    if (f) {
        fclose(f);
    }
    return n;
}

static void remove_tmp_files(void) {
    for (int i = n_tmp_files - 1; i >= 0; --i) {
        remove(tmp_files[i]);
    }
    remove(tmp_dir);
}

/* ---- helpers ----------------------------------------------------------------------- */

/* Imports a file that must load; NULL (and a failed check) otherwise. */
static mesh *import_ok(const char *path) {
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_mesh_import_file(path, NULL, &m, &err), &err);
    return m;
}

/* Imports a file that must fail with `want`; checks that the message names the path and
 * contains `needle`. */
static void import_fails(const char *path, const scene_mesh_import_options *opt, bo_status want,
                         const char *needle) {
    mesh *m = (mesh *)&m; /* must be reset to NULL */
    bo_error err;
    bo_error_clear(&err);
    bo_status st = scene_mesh_import_file(path, opt, &m, &err);
    CHECK_EQ(st, want);
    CHECK_EQ(err.status, want);
    CHECK(m == NULL);
    CHECK_CONTAINS(err.message, path);
    CHECK_CONTAINS(err.message, needle);
    if (st == BO_OK) {
        mesh_destroy(m);
    }
}

static void check_corner(const mesh *m, uint32_t tri, int corner, float x, float y, float z) {
    CHECK_LT(tri, mesh_n_triangles(m));
    if (tri >= mesh_n_triangles(m)) {
        return;
    }
    float v[3][3];
    mesh_triangle(m, tri, v[0], v[1], v[2]);
    CHECK_DBL_EQ(v[corner][0], x);
    CHECK_DBL_EQ(v[corner][1], y);
    CHECK_DBL_EQ(v[corner][2], z);
}

/* Coordinates with few decimals, which assimp's fast_atof reads exactly. */
static const char *const obj_two_tris = "# two triangles\n"
                                        "o thing\n"
                                        "v 0.5 -2.25 3\n"
                                        "v 1000 0.125 -7.5\n"
                                        "v -1 2 0.75\n"
                                        "v 4 4 4\n"
                                        "vn 0 0 1\n"
                                        "f 1 2 3\n"
                                        "f 4//1 1//1 3//1\n";

/* ---- the cases -------------------------------------------------------------------- */

static void test_obj_counts_and_coordinates(void) {
    mesh *m = import_ok(write_text("two.obj", obj_two_tris));
    if (!m) {
        return;
    }
    CHECK_EQ(mesh_n_triangles(m), 2);
    /* assimp's OBJ reader writes one vertex per face corner. */
    CHECK_EQ(mesh_n_vertices(m), 6);
    check_corner(m, 0, 0, 0.5f, -2.25f, 3.0f);
    check_corner(m, 0, 1, 1000.0f, 0.125f, -7.5f);
    check_corner(m, 0, 2, -1.0f, 2.0f, 0.75f);
    check_corner(m, 1, 0, 4.0f, 4.0f, 4.0f);
    check_corner(m, 1, 1, 0.5f, -2.25f, 3.0f);
    check_corner(m, 1, 2, -1.0f, 2.0f, 0.75f);
    aabb b = mesh_bounds(m);
    CHECK(aabb_equal(&b, &(aabb){{-1.0f, -2.25f, -7.5f}, {1000.0f, 4.0f, 4.0f}}));
    mesh_destroy(m);
}

static void test_obj_polygons_are_triangulated_and_lines_skipped(void) {
    const char *text = "v 0 0 0\nv 2 0 0\nv 2 3 0\nv 0 3 0\nv 1 1 1\n"
                       "f 1 2 3 4\n" /* quad: 2 triangles */
                       "l 1 5\n"     /* line: skipped */
                       "p 5\n"       /* point: skipped */
                       "f 1 2 5\n";
    mesh *m = import_ok(write_text("quad.obj", text));
    if (!m) {
        return;
    }
    CHECK_EQ(mesh_n_triangles(m), 3);
    /* The quad's two triangles cover exactly its area: 6 = 2 * 3. */
    double area = 0.0;
    for (uint32_t t = 0; t < 2 && t < mesh_n_triangles(m); ++t) {
        float a[3], b[3], c[3];
        mesh_triangle(m, t, a, b, c);
        CHECK_DBL_EQ(a[2], 0.0);
        CHECK_DBL_EQ(b[2], 0.0);
        CHECK_DBL_EQ(c[2], 0.0);
        double e1x = (double)b[0] - (double)a[0], e1y = (double)b[1] - (double)a[1];
        double e2x = (double)c[0] - (double)a[0], e2y = (double)c[1] - (double)a[1];
        area += 0.5 * fabs(e1x * e2y - e1y * e2x);
    }
    CHECK_DBL_EQ(area, 6.0);
    check_corner(m, 2, 2, 1.0f, 1.0f, 1.0f);
    mesh_destroy(m);
}

/* An ASCII PLY header; printf arguments: vertex count, face count. */
#define PLY_HEADER                                                                                 \
    "ply\n"                                                                                        \
    "format ascii 1.0\n"                                                                           \
    "element vertex %d\n"                                                                          \
    "property float x\n"                                                                           \
    "property float y\n"                                                                           \
    "property float z\n"                                                                           \
    "element face %d\n"                                                                            \
    "property list uchar int vertex_indices\n"                                                     \
    "end_header\n"

static const char *write_ply(const char *name, int n_vertices, int n_faces, const char *body) {
    char text[2048];
    int n = snprintf(text, sizeof text, PLY_HEADER, n_vertices, n_faces);
    snprintf(text + n, sizeof text - (size_t)n, "%s", body);
    return write_text(name, text);
}

static void test_ply_ascii(void) {
    const char *body = "0 0 0\n"
                       "1.5 0 0\n"
                       "9 9 9\n" /* unreferenced: kept */
                       "0 2.5 0\n"
                       "3 0 1 3\n";
    mesh *m = import_ok(write_ply("tri.ply", 4, 1, body));
    if (!m) {
        return;
    }
    CHECK_EQ(mesh_n_triangles(m), 1);
    CHECK_EQ(mesh_n_vertices(m), 4); /* the PLY reader keeps the file's vertex array */
    check_corner(m, 0, 0, 0.0f, 0.0f, 0.0f);
    check_corner(m, 0, 1, 1.5f, 0.0f, 0.0f);
    check_corner(m, 0, 2, 0.0f, 2.5f, 0.0f);
    mesh_destroy(m);
}

/* A glTF scene with one triangle instanced by two translated nodes: node transforms
 * must be applied and both instances kept. */
static void test_gltf_transforms_applied(void) {
    const char *text =
        "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0,1]}],"
        "\"nodes\":[{\"mesh\":0,\"translation\":[10,0,0]},"
        "{\"mesh\":0,\"translation\":[0,20,0]}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}],"
        "\"buffers\":[{\"uri\":\"data:application/octet-stream;base64,"
        "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA\",\"byteLength\":36}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,"
        "\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0]}]}";
    mesh *m = import_ok(write_text("inst.gltf", text));
    if (!m) {
        return;
    }
    CHECK_EQ(mesh_n_triangles(m), 2);
    aabb b = mesh_bounds(m);
    CHECK(aabb_equal(&b, &(aabb){{0.0f, 0.0f, 0.0f}, {11.0f, 21.0f, 0.0f}}));
    /* Each instance is the unit triangle moved by its node's translation. */
    int moved_x = 0, moved_y = 0;
    for (uint32_t t = 0; t < mesh_n_triangles(m); ++t) {
        aabb tb = mesh_triangle_bounds(m, t);
        moved_x += aabb_equal(&tb, &(aabb){{10.0f, 0.0f, 0.0f}, {11.0f, 1.0f, 0.0f}});
        moved_y += aabb_equal(&tb, &(aabb){{0.0f, 20.0f, 0.0f}, {1.0f, 21.0f, 0.0f}});
    }
    CHECK_EQ(moved_x, 1);
    CHECK_EQ(moved_y, 1);
    mesh_destroy(m);
}

static bool meshes_have_same_triangles(const mesh *a, const mesh *b) {
    if (mesh_n_triangles(a) != mesh_n_triangles(b)) {
        return false;
    }
    for (uint32_t t = 0; t < mesh_n_triangles(a); ++t) {
        float va[9], vb[9];
        mesh_triangle(a, t, va, va + 3, va + 6);
        mesh_triangle(b, t, vb, vb + 3, vb + 6);
        for (int k = 0; k < 9; ++k) {
            if (va[k] != vb[k]) {
                return false;
            }
        }
    }
    return true;
}

static void test_gz_same_as_plain(void) {
    mesh *plain = import_ok(write_text("plain.obj", obj_two_tris));
    mesh *gz = import_ok(write_gz("packed.obj.gz", obj_two_tris));
    mesh *upper = import_ok(write_gz("PACKED.OBJ.GZ", obj_two_tris));
    if (plain && gz && upper) {
        CHECK(meshes_have_same_triangles(plain, gz));
        CHECK(meshes_have_same_triangles(plain, upper));
    }
    mesh_destroy(upper);
    mesh_destroy(gz);
    mesh_destroy(plain);

    /* The inner extension picks the reader: PLY content in a .ply.gz. */
    char ply[1024];
    int n = snprintf(ply, sizeof ply, PLY_HEADER, 3, 1);
    snprintf(ply + n, sizeof ply - (size_t)n, "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    mesh *m = import_ok(write_gz("tri.ply.gz", ply));
    if (m) {
        CHECK_EQ(mesh_n_triangles(m), 1);
        check_corner(m, 0, 1, 1.0f, 0.0f, 0.0f);
    }
    mesh_destroy(m);

    /* Two gzip members back to back decode as one stream, as gunzip does. */
    const char *first = write_gz("m1.obj.gz", "v 0 0 0\nv 1 0 0\n");
    const char *second = write_gz("m2.obj.gz", "v 0 1 0\nf 1 2 3\n");
    unsigned char both[512];
    size_t n1 = 0, n2 = 0;
    FILE *f1 = fopen(first, "rb"), *f2 = fopen(second, "rb");
    CHECK(f1 && f2);
    if (f1 && f2) {
        n1 = fread(both, 1, sizeof both, f1);
        n2 = fread(both + n1, 1, sizeof both - n1, f2);
    }
    if (f1) {
        fclose(f1);
    }
    if (f2) {
        fclose(f2);
    }
    m = import_ok(write_bytes("multi.obj.gz", both, n1 + n2));
    if (m) {
        CHECK_EQ(mesh_n_triangles(m), 1);
        check_corner(m, 0, 2, 0.0f, 1.0f, 0.0f);
    }
    mesh_destroy(m);
}

static void test_gz_errors(void) {
    /* Not gzip at all, although named .gz. */
    import_fails(write_text("text.obj.gz", obj_two_tris), NULL, BO_ERR_PARSE,
                 "not valid gzip data");
    import_fails(write_text("empty.obj.gz", ""), NULL, BO_ERR_PARSE, "empty file");
    /* Cut in the middle of the deflate stream. */
    const char *whole = write_gz("whole.obj.gz", obj_two_tris);
    unsigned char bytes[1024] = {0};
    FILE *f = fopen(whole, "rb");
    size_t n = f ? fread(bytes, 1, sizeof bytes, f) : 0;
    if (f) {
        fclose(f);
    }
    CHECK_GT(n, 20);
    if (n <= 20) {
        return;
    }
    import_fails(write_bytes("cut.obj.gz", bytes, n / 2), NULL, BO_ERR_PARSE, "truncated");
    /* A flipped byte in the middle: inflate or the CRC check must notice. */
    bytes[n / 2] ^= 0x5a;
    import_fails(write_bytes("flip.obj.gz", bytes, n), NULL, BO_ERR_PARSE, "gzip");
    /* Valid gzip of nothing. */
    import_fails(write_gz("nothing.obj.gz", ""), NULL, BO_ERR_INVALID_ARG, "no triangles");
}

static void test_degenerate_triangles_kept(void) {
    const char *text = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\n"
                       "f 1 2 3\n"  /* collinear: zero area */
                       "f 1 2 4\n"  /* a proper triangle */
                       "f 1 2 4\n"  /* its duplicate */
                       "f 1 1 2\n"; /* a repeated corner */
    mesh *m = import_ok(write_text("degen.obj", text));
    if (!m) {
        return;
    }
    CHECK_EQ(mesh_n_triangles(m), 4);
    CHECK_EQ(mesh_count_degenerate(m), 2);
    check_corner(m, 0, 2, 2.0f, 0.0f, 0.0f);
    check_corner(m, 3, 1, 0.0f, 0.0f, 0.0f);
    mesh_destroy(m);
}

static void test_missing_and_unreadable(void) {
    const char *missing = tmp_path("does_not_exist.obj");
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(scene_mesh_import_file(missing, NULL, &m, &err), BO_ERR_IO);
    CHECK_CONTAINS(err.message, missing);
    CHECK_CONTAINS(err.message, strerror(ENOENT));
    CHECK_EQ(err.saved_errno, ENOENT);
    import_fails(tmp_path("does_not_exist.obj.gz"), NULL, BO_ERR_IO, strerror(ENOENT));
    /* A directory opens but cannot be read. */
    import_fails(tmp_dir, NULL, BO_ERR_IO, strerror(EISDIR));
}

static void test_garbage(void) {
    const char garbage[] = "\x01\x02\x03\xff\xfe garbage \x7f\n\x00\x10";
    import_fails(write_bytes("garbage.ply", garbage, sizeof garbage), NULL, BO_ERR_PARSE,
                 "magic number");
    import_fails(write_bytes("garbage.xyz", garbage, sizeof garbage), NULL, BO_ERR_PARSE,
                 "No suitable reader");
    /* A PLY whose face uses a vertex it does not have. */
    import_fails(write_ply("badindex.ply", 3, 1, "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"), NULL,
                 BO_ERR_PARSE, "mesh 0 face 0 uses vertex 7 but the mesh has 3 vertices");
    /* assimp's OBJ reader reads unknown text as an empty scene: no triangles. */
    import_fails(write_bytes("garbage.obj", garbage, sizeof garbage), NULL, BO_ERR_INVALID_ARG,
                 "no triangles");
}

static void test_no_triangles(void) {
    import_fails(write_text("empty.obj", ""), NULL, BO_ERR_INVALID_ARG, "no triangles");
    import_fails(write_text("lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\np 1\n"), NULL,
                 BO_ERR_INVALID_ARG, "no triangles (3 point/line primitives skipped)");
    import_fails(write_ply("nofaces.ply", 3, 0, "0 0 0\n1 0 0\n0 1 0\n"), NULL, BO_ERR_INVALID_ARG,
                 "no triangles");
    /* Vertices without any face (assimp's PreTransformVertices alone would call this
     * "No output meshes: all meshes are orphaned"). */
    import_fails(write_text("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), NULL, BO_ERR_INVALID_ARG,
                 "no triangles");
}

static void test_non_finite_vertices(void) {
    /* The bad `v` line is the file's first, but the OBJ reader numbers vertices by face
     * corner: faces "2 3 4" then "1 2 3" put it at imported vertex 3. */
    import_fails(write_text("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                                       "f 2 3 4\nf 1 2 3\n"),
                 NULL, BO_ERR_INVALID_ARG, "vertex 3 has a non-finite coordinate (x = nan)");
    import_fails(write_text("inf.obj", "v 0 0 0\nv 1 -inf 0\nv 0 1 0\nf 1 2 3\n"), NULL,
                 BO_ERR_INVALID_ARG, "vertex 1 has a non-finite coordinate (y = -inf)");
    /* 1e39 is beyond float range: assimp's float parser overflows it to inf. */
    import_fails(write_text("huge.obj", "v 0 0 0\nv 1 0 0\nv 0 1 1e39\nf 1 2 3\n"), NULL,
                 BO_ERR_INVALID_ARG, "vertex 2 has a non-finite coordinate (z = inf)");
    /* The PLY reader keeps the file's numbering. */
    import_fails(write_ply("nan.ply", 4, 1, "0 0 0\n1 0 0\n0 1 0\n0 NaN 0\n3 0 3 1\n"), NULL,
                 BO_ERR_INVALID_ARG, "vertex 3 has a non-finite coordinate (y = nan)");
    import_fails(write_gz("nan.obj.gz", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n"), NULL,
                 BO_ERR_INVALID_ARG, "vertex 2 has a non-finite");
}

static void test_size_cap(void) {
    scene_mesh_import_options opt;
    scene_mesh_import_options_defaults(&opt);
    CHECK_EQ(opt.max_bytes, (uint64_t)2 << 30);

    const char *path = write_text("capped.obj", obj_two_tris);
    long size = file_size(path);
    CHECK_GT(size, 0);
    opt.max_bytes = (uint64_t)size - 1;
    import_fails(path, &opt, BO_ERR_LIMIT, "limit");
    opt.max_bytes = (uint64_t)size; /* the cap is inclusive */
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_mesh_import_file(path, &opt, &m, &err), &err);
    mesh_destroy(m);

    /* A .gz whose compressed size passes but whose content does not. */
    static char big[64 * 1024];
    size_t used = 0;
    while (used + 32 < sizeof big) {
        used += (size_t)snprintf(big + used, sizeof big - used, "v 0 0 0\n");
    }
    snprintf(big + used, sizeof big - used, "f 1 2 3\n");
    const char *gz = write_gz("bomb.obj.gz", big);
    long gz_size = file_size(gz);
    CHECK_GT(gz_size, 0);
    CHECK_LT(gz_size, 4096);
    opt.max_bytes = 4096;
    import_fails(gz, &opt, BO_ERR_LIMIT, "decompressed data is more than the limit");
    opt.max_bytes = (uint64_t)gz_size - 1;
    import_fails(gz, &opt, BO_ERR_LIMIT, "file is");
    opt.max_bytes = strlen(big);
    bo_error_clear(&err);
    CHECK_OK(scene_mesh_import_file(gz, &opt, &m, &err), &err);
    if (m) {
        CHECK_EQ(mesh_n_triangles(m), 1);
    }
    mesh_destroy(m);
}

static void test_first_error_wins(void) {
    bo_error err;
    bo_error_clear(&err);
    bo_error_set(&err, BO_ERR_CONFLICT, "earlier");
    mesh *m = NULL;
    const char *missing = tmp_path("also_missing.obj");
    CHECK_EQ(scene_mesh_import_file(missing, NULL, &m, &err), BO_ERR_IO);
    CHECK_EQ(err.status, BO_ERR_CONFLICT);
    CHECK_STR_EQ(err.message, "earlier");
    /* A NULL err is allowed. */
    CHECK_EQ(scene_mesh_import_file(missing, NULL, &m, NULL), BO_ERR_IO);
    CHECK(m == NULL);
}

int main(int argc, char **argv) {
    const char *base = getenv("TMPDIR");
    snprintf(tmp_dir, sizeof tmp_dir, "%s/bo_mesh_import_XXXXXX", base && *base ? base : "/tmp");
    if (!mkdtemp(tmp_dir)) {
        fprintf(stderr, "mkdtemp(%s): %s\n", tmp_dir, strerror(errno));
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_obj_counts_and_coordinates),
        BO_TEST(test_obj_polygons_are_triangulated_and_lines_skipped),
        BO_TEST(test_ply_ascii),
        BO_TEST(test_gltf_transforms_applied),
        BO_TEST(test_gz_same_as_plain),
        BO_TEST(test_gz_errors),
        BO_TEST(test_degenerate_triangles_kept),
        BO_TEST(test_missing_and_unreadable),
        BO_TEST(test_garbage),
        BO_TEST(test_no_triangles),
        BO_TEST(test_non_finite_vertices),
        BO_TEST(test_size_cap),
        BO_TEST(test_first_error_wins),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    remove_tmp_files();
    return rc;
}
