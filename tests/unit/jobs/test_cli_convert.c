/* `bvhopt convert`: the bunny written as a mesh2 scene reads back through our parser
 * with exactly the mesh's triangles (every corner bit for bit, so the same count and
 * bounding box), the normals are the area-weighted ones, the camera frames the box for
 * the image size asked, and the file is written atomically. Usage and input errors. */
#include "check.h"
#include "cli_run.h"
#include "core/scene.h"
#include "scenes/mesh_import.h"
#include "scenes/scene_parse.h"

static const char *const header = "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n";

/* Parses path with our parser; NULL (and a failure) on error. */
static scene *parse_scene(const char *path, scene_warnings *w) {
    scene *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_parse_file(path, NULL, &s, w, &err), &err);
    if (s) {
        CHECK_OK(scene_check(s, &err), &err);
    }
    return s;
}

static mesh *flatten(const scene *s) {
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_flatten(s, &m, NULL, &err), &err);
    return m;
}

/* Every triangle of got has exactly the corners of the same triangle of want. */
static void check_same_triangles(const mesh *want, const mesh *got) {
    CHECK_EQ(mesh_n_triangles(got), mesh_n_triangles(want));
    uint32_t n = mesh_n_triangles(got) < mesh_n_triangles(want) ? mesh_n_triangles(got)
                                                                : mesh_n_triangles(want);
    uint32_t differ = 0;
    for (uint32_t t = 0; t < n; ++t) {
        float a[3][3], b[3][3];
        mesh_triangle(want, t, a[0], a[1], a[2]);
        mesh_triangle(got, t, b[0], b[1], b[2]);
        for (int c = 0; c < 3; ++c) {
            for (int k = 0; k < 3; ++k) {
                differ += a[c][k] != b[c][k];
            }
        }
    }
    CHECK_EQ(differ, 0);
    aabb bw = mesh_bounds(want), bg = mesh_bounds(got);
    for (int k = 0; k < 3; ++k) {
        CHECK_DBL_EQ(bg.min[k], bw.min[k]);
        CHECK_DBL_EQ(bg.max[k], bw.max[k]);
    }
}

static mesh *import_bunny(void) {
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_mesh_import_file(bunny, NULL, &m, &err), &err);
    return m;
}

static bool file_exists(const char *path) {
    FILE *f = fopen(path, "rb");
    if (f) {
        fclose(f);
    }
    return f != NULL;
}

/* Runs `convert bunny -o path [extra...]`, expecting success and the header. */
static void convert_bunny(const char *path, const char *const *extra) {
    const char *args[16] = {"convert", bunny, "-o", path};
    size_t n = 4;
    for (; extra && extra[n - 4] && n < 15; ++n) {
        args[n] = extra[n - 4];
    }
    args[n] = NULL;
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    CHECK_CONTAINS(r.out, "3674 triangles");
    run_free(&r);
    char *text = slurp(path);
    CHECK(text && strncmp(text, header, strlen(header)) == 0);
    free(text);
    char tmp[700];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    CHECK(!file_exists(tmp)); /* renamed into place */
}

static void test_convert_round_trip(void) {
    char path[600];
    snprintf(path, sizeof path, "%s/bunny.pov", tmp_dir);
    convert_bunny(path, NULL);
    mesh *want = import_bunny();
    scene_warnings *w = NULL;
    CHECK_OK(scene_warnings_create(&w, NULL), NULL);
    scene *s = parse_scene(path, w);
    if (s && want) {
        CHECK_EQ(scene_warnings_total(w), 0);
        CHECK(s->has_camera);
        CHECK(s->has_background);
        CHECK_EQ(s->n_lights, 1);
        CHECK_EQ(s->n_meshes, 1);
        CHECK_EQ(s->meshes[0].kind, SCENE_MESH_MESH2);
        CHECK_EQ(s->meshes[0].n_normals, 0);
        CHECK_EQ(s->meshes[0].n_vertices, 1839); /* welded: the OBJ's vertices */
        CHECK_EQ(scene_count_triangles(s), BUNNY_TRIANGLES);
        CHECK_DBL_EQ(s->materials[s->instances[0].material_idx].diffuse, 0.7);
        mesh *got = flatten(s);
        if (got) {
            check_same_triangles(want, got);
        }
        mesh_destroy(got);
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
    mesh_destroy(want);
    remove(path);
}

/* The area-weighted normal of every vertex, recomputed from the parsed mesh. */
static void test_convert_normals(void) {
    char path[600];
    snprintf(path, sizeof path, "%s/bunny_n.pov", tmp_dir);
    const char *extra[] = {"--normals", NULL};
    convert_bunny(path, extra);
    scene_warnings *w = NULL;
    CHECK_OK(scene_warnings_create(&w, NULL), NULL);
    scene *s = parse_scene(path, w);
    mesh *want = import_bunny();
    if (s && want) {
        CHECK_EQ(scene_warnings_total(w), 0);
        const scene_mesh *m = &s->meshes[0];
        CHECK_EQ(m->n_normals, m->n_vertices);
        double *sum = calloc(3 * (size_t)m->n_vertices, sizeof(double));
        for (uint32_t t = 0; sum && t < m->n_triangles; ++t) {
            const uint32_t *ix = m->indices + 3 * (size_t)t;
            const float *p0 = m->positions + 3 * ix[0], *p1 = m->positions + 3 * ix[1],
                        *p2 = m->positions + 3 * ix[2];
            double e1[3], e2[3];
            for (int k = 0; k < 3; ++k) {
                e1[k] = (double)p1[k] - (double)p0[k];
                e2[k] = (double)p2[k] - (double)p0[k];
            }
            double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                           e1[0] * e2[1] - e1[1] * e2[0]};
            for (int c = 0; c < 3; ++c) {
                for (int k = 0; k < 3; ++k) {
                    sum[3 * ix[c] + k] += n[k];
                }
            }
        }
        double worst = 0.0;
        for (uint32_t v = 0; sum && v < m->n_vertices; ++v) {
            const double *a = sum + 3 * v;
            double len = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
            CHECK_DBL_GT(len, 0.0);
            for (int k = 0; k < 3; ++k) {
                double d = fabs(a[k] / len - (double)m->normals[3 * v + k]);
                worst = d > worst ? d : worst;
            }
        }
        /* normal_indices were left out: the face indices are reused. */
        uint32_t reused = 0;
        for (size_t c = 0; m->normal_indices && c < 3 * (size_t)m->n_triangles; ++c) {
            reused += m->normal_indices[c] == m->indices[c];
        }
        CHECK_EQ(reused, 3 * m->n_triangles);
        CHECK_DBL_LT(worst, 1e-6);
        free(sum);
        mesh *got = flatten(s);
        if (got) {
            check_same_triangles(want, got);
        }
        mesh_destroy(got);
    }
    mesh_destroy(want);
    scene_destroy(s);
    scene_warnings_destroy(w);
    remove(path);
}

/* Every corner of the mesh's box projects inside the image, in front of the camera. */
static void check_framing(const char *w_text, const char *h_text, double aspect) {
    char path[600];
    snprintf(path, sizeof path, "%s/framed.pov", tmp_dir);
    const char *extra[] = {"--width", w_text, "--height", h_text, NULL};
    convert_bunny(path, extra);
    scene *s = parse_scene(path, NULL);
    mesh *m = s ? flatten(s) : NULL;
    scene_camera_view v;
    if (m && s && scene_camera_resolve(&s->camera, &v, NULL) == BO_OK) {
        aabb box = mesh_bounds(m);
        double dd = 0, rr = 0, uu = 0;
        for (int k = 0; k < 3; ++k) {
            dd += v.direction[k] * v.direction[k];
            rr += v.right[k] * v.right[k];
            uu += v.up[k] * v.up[k];
        }
        CHECK_NEAR(sqrt(rr / uu), aspect, 1e-12);
        bool inside_box = true;
        for (int k = 0; k < 3; ++k) {
            inside_box = inside_box && v.location[k] >= (double)box.min[k] &&
                         v.location[k] <= (double)box.max[k];
        }
        CHECK(!inside_box);
        for (int c = 0; c < 8; ++c) {
            double p[3] = {(c & 1) ? (double)box.max[0] : (double)box.min[0],
                           (c & 2) ? (double)box.max[1] : (double)box.min[1],
                           (c & 4) ? (double)box.max[2] : (double)box.min[2]};
            double a = 0, b = 0, e = 0;
            for (int k = 0; k < 3; ++k) {
                double q = p[k] - v.location[k];
                a += q * v.direction[k] / dd;
                b += q * v.right[k] / rr;
                e += q * v.up[k] / uu;
            }
            CHECK_DBL_GT(a, 0.0);
            CHECK_DBL_LE(fabs(b / a), 0.5); /* x0 in [-0.5, 0.5] */
            CHECK_DBL_LE(fabs(e / a), 0.5);
        }
    } else {
        CHECK(!"the converted scene did not parse, flatten and resolve");
    }
    mesh_destroy(m);
    scene_destroy(s);
    remove(path);
}

static void test_convert_camera_frames_the_mesh(void) {
    check_framing("640", "480", 640.0 / 480.0);
    check_framing("300", "600", 0.5);
    check_framing("64", "48", 64.0 / 48.0);
}

/* A .pov scene converts too: its world-space triangles, read back unchanged. */
static void test_convert_pov_scene(void) {
    const char *src = BO_SOURCE_DIR "/scenes/files/c_two_lights_transforms.pov";
    char path[600];
    snprintf(path, sizeof path, "%s/c.pov", tmp_dir);
    const char *args[] = {"convert", src, "-o", path, NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_CONTAINS(r.out, "236 triangles");
    run_free(&r);
    scene *orig = parse_scene(src, NULL), *back = parse_scene(path, NULL);
    mesh *a = orig ? flatten(orig) : NULL, *b = back ? flatten(back) : NULL;
    if (a && b) {
        check_same_triangles(a, b);
    }
    mesh_destroy(a);
    mesh_destroy(b);
    scene_destroy(orig);
    scene_destroy(back);
    remove(path);
}

static void test_convert_errors(void) {
    enum { U = 2, I = 1 };
    char out[600], missing[600], no_dir[600];
    snprintf(out, sizeof out, "%s/never.pov", tmp_dir);
    const char *no_out[] = {"convert", bunny, NULL};
    expect_failure(no_out, U, "missing -o SCENE.pov");
    const char *no_in[] = {"convert", "-o", out, NULL};
    expect_failure(no_in, U, "missing MESH");
    const char *zero[] = {"convert", bunny, "-o", out, "--width", "0", NULL};
    expect_failure(zero, U, "--width must be an integer in 1..65536");
    const char *tall[] = {"convert", bunny, "-o", out, "--height", "70000", NULL};
    expect_failure(tall, U, "--height must be an integer in 1..65536");
    const char *self[] = {"convert", bunny, "-o", bunny, NULL};
    expect_failure(self, U, "would overwrite MESH");
    snprintf(missing, sizeof missing, "%s/none.obj", tmp_dir);
    const char *miss[] = {"convert", missing, "-o", out, NULL};
    expect_failure(miss, I, missing);
    snprintf(no_dir, sizeof no_dir, "%s/no/such/dir/x.pov", tmp_dir);
    const char *bad_out[] = {"convert", bunny, "-o", no_dir, NULL};
    expect_failure(bad_out, I, "cannot write");
    CHECK(!file_exists(out));
}

int main(int argc, char **argv) {
    if (!cli_run_setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_convert_round_trip),
        BO_TEST(test_convert_normals),
        BO_TEST(test_convert_camera_frames_the_mesh),
        BO_TEST(test_convert_pov_scene),
        BO_TEST(test_convert_errors),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    cli_run_teardown();
    return rc || bo_test_failures ? 1 : 0;
}
