/* `bvhopt generate`: every kind writes a scene that starts with #version 3.7 and
 * assumed_gamma 1.0, parses without warnings, has a camera and a light, holds the
 * expected number of triangles, has the property its kind is named for, and gives a BVH
 * that passes bvh_validate with every builder (and through `bvhopt build`). Same seed,
 * same bytes. Usage errors. */
#include "check.h"
#include "cli_run.h"
#include "core/build.h"
#include "core/bvh.h"
#include "core/scene.h"
#include "scenes/scene_parse.h"

static double norm_f(const float *p) {
    double x = (double)p[0], y = (double)p[1], z = (double)p[2];
    return sqrt(x * x + y * y + z * z);
}

static const char *const header = "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n";

typedef struct kind_case {
    const char *name;
    const char *size;
    uint64_t triangles; /* computed here from the documented formula */
    bool random;        /* the seed changes the scene */
    void (*property)(const scene *s, const mesh *m);
    bool warns; /* POV-Ray (and so the parser) warns about the scene on purpose */
} kind_case;

/* room: a box 10^4 across and an object of radius about 1 at the origin. */
static void room_property(const scene *s, const mesh *m) {
    aabb box = mesh_bounds(m);
    CHECK_DBL_GE(box.max[0] - box.min[0], 1e4);
    CHECK_EQ(s->n_meshes, 2);
    const scene_mesh *obj = &s->meshes[1];
    for (uint32_t v = 0; v < obj->n_vertices; ++v) {
        const float *p = obj->positions + 3 * v;
        CHECK_DBL_LE(norm_f(p), 1.1);
    }
}

/* far: every vertex about 10^5 from the origin. */
static void far_property(const scene *s, const mesh *m) {
    (void)s;
    const float *p = mesh_positions(m);
    for (uint32_t v = 0; v < mesh_n_vertices(m); ++v) {
        CHECK_NEAR(norm_f(p + 3 * v), 1e5, 1e-4); /* within 10 of 1e5 */
    }
}

/* slivers: height over longest edge about 1e-5 for every triangle. */
static void slivers_property(const scene *s, const mesh *m) {
    (void)s;
    for (uint32_t t = 0; t < mesh_n_triangles(m); ++t) {
        float a[3], b[3], c[3];
        mesh_triangle(m, t, a, b, c);
        double e1[3], e2[3], base2 = 0;
        for (int k = 0; k < 3; ++k) {
            e1[k] = (double)b[k] - (double)a[k];
            e2[k] = (double)c[k] - (double)a[k];
            base2 += e1[k] * e1[k];
        }
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]};
        double area2 = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double aspect = area2 / base2; /* height / base */
        CHECK_DBL_GT(aspect, 0.5e-5);
        CHECK_DBL_LT(aspect, 2e-5);
    }
}

/* coplanar: y = 0 everywhere, and triangle 4k+3 repeats 4k+2 exactly. */
static void coplanar_property(const scene *s, const mesh *m) {
    (void)s;
    const float *p = mesh_positions(m);
    for (uint32_t v = 0; v < mesh_n_vertices(m); ++v) {
        CHECK_DBL_EQ(p[3 * v + 1], 0.0);
    }
    for (uint32_t t = 3; t < mesh_n_triangles(m); t += 4) {
        float a[3][3], b[3][3];
        mesh_triangle(m, t - 1, a[0], a[1], a[2]);
        mesh_triangle(m, t, b[0], b[1], b[2]);
        CHECK_EQ(memcmp(a, b, sizeof a), 0);
    }
}

/* hairball: inside a ball of radius 2 (strands of length <= 1 from the unit ball). */
static void hairball_property(const scene *s, const mesh *m) {
    (void)s;
    aabb box = mesh_bounds(m);
    for (int k = 0; k < 3; ++k) {
        CHECK_DBL_GE(box.min[k], -2.0);
        CHECK_DBL_LE(box.max[k], 2.0);
    }
}

/* axis: every triangle lies in an axis-aligned plane; the camera looks along +z. */
static void axis_property(const scene *s, const mesh *m) {
    for (uint32_t t = 0; t < mesh_n_triangles(m); ++t) {
        float a[3], b[3], c[3];
        mesh_triangle(m, t, a, b, c);
        int flat_axes = 0;
        for (int k = 0; k < 3; ++k) {
            flat_axes += a[k] == b[k] && b[k] == c[k];
        }
        CHECK_EQ(flat_axes, 1);
    }
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&s->camera, &v, NULL), NULL);
    CHECK_DBL_EQ(v.direction[0], 0.0);
    CHECK_DBL_EQ(v.direction[1], 0.0);
    CHECK_DBL_GT(v.direction[2], 0.0);
    CHECK_DBL_EQ(s->lights[0].position[0], 0.0);
    CHECK_DBL_EQ(s->lights[0].position[1], 0.0);
}

/* far6: every vertex about 10^6 from the origin. */
static void far6_property(const scene *s, const mesh *m) {
    (void)s;
    const float *p = mesh_positions(m);
    for (uint32_t v = 0; v < mesh_n_vertices(m); ++v) {
        CHECK_NEAR(norm_f(p + 3 * v), 1e6, 1e-5); /* within 10 of 1e6 */
    }
}

/* contact: millimetre scale, nothing below the ground, one grazing light. */
static void contact_property(const scene *s, const mesh *m) {
    aabb box = mesh_bounds(m);
    CHECK_DBL_GE(box.min[0], -0.035);
    CHECK_DBL_LE(box.max[0], 0.035);
    CHECK_DBL_GE(box.min[1], 0.0);
    CHECK_DBL_LE(box.max[1], 0.01);
    CHECK_EQ(s->n_lights, 1);
    CHECK_DBL_LE(s->lights[0].position[1], sin(15.5 * 3.14159265358979 / 180.0));
}

/* nearlight: five lights, the second lying on the ground (y = 0), the others off it. */
static void nearlight_property(const scene *s, const mesh *m) {
    (void)m;
    CHECK_EQ(s->n_lights, 5);
    if (s->n_lights == 5) {
        CHECK_DBL_EQ(s->lights[1].position[1], 0.0);
        CHECK_DBL_GE(s->lights[2].position[1], 1e-4);
        CHECK_DBL_LE(s->lights[2].position[1], 1e-2);
    }
}

/* sharedvert: corners at z = 480 on odd integers, at z = 240 on half-integers. */
static void sharedvert_property(const scene *s, const mesh *m) {
    (void)s;
    const float *p = mesh_positions(m);
    uint32_t on_rays = 0;
    for (uint32_t v = 0; v < mesh_n_vertices(m); ++v) {
        double x = (double)p[3 * v], y = (double)p[3 * v + 1], z = (double)p[3 * v + 2];
        if (z == 480.0) {
            on_rays += fmod(fabs(x), 2.0) == 1.0 && fmod(fabs(y), 2.0) == 1.0;
        } else if (z == 240.0) {
            on_rays += fmod(fabs(x), 1.0) == 0.5 && fmod(fabs(y), 1.0) == 0.5;
        } else {
            on_rays += z == 120.0 || z == 960.0; /* the cone's apex, the back wall */
        }
    }
    CHECK_EQ(on_rays, mesh_n_vertices(m));
}

/* scaledclose: a ground 10^4 or more across, the camera 0.01 to 0.1 above it. */
static void scaledclose_property(const scene *s, const mesh *m) {
    aabb box = mesh_bounds(m);
    CHECK_DBL_GE(box.max[0] - box.min[0], 1e4);
    CHECK_DBL_GE(s->camera.location[1], 0.01);
    CHECK_DBL_LE(s->camera.location[1], 0.1);
}

/* coplanarcolor: every corner in the plane of the first triangle, one material each. */
static void coplanarcolor_property(const scene *s, const mesh *m) {
    float a[3], b[3], c[3];
    mesh_triangle(m, 0, a, b, c);
    double e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)b[k] - (double)a[k];
        e2[k] = (double)c[k] - (double)a[k];
    }
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                   e1[0] * e2[1] - e1[1] * e2[0]};
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    const float *p = mesh_positions(m);
    for (uint32_t v = 0; v < mesh_n_vertices(m); ++v) {
        double d = 0.0;
        for (int k = 0; k < 3; ++k) {
            d += ((double)p[3 * v + k] - (double)a[k]) * n[k] / len;
        }
        CHECK_DBL_LE(fabs(d), 1e-5);
    }
    CHECK_GE(s->n_materials, mesh_n_triangles(m) / 2);
}

/* smoothnormals and deepunion: within a few units of the origin. */
static void near_origin_property(const scene *s, const mesh *m) {
    (void)s;
    aabb box = mesh_bounds(m);
    for (int k = 0; k < 3; ++k) {
        CHECK_DBL_GE(box.min[k], -5.0);
        CHECK_DBL_LE(box.max[k], 5.0);
    }
}

/* distant: geometry beyond 10^7 and near the camera. */
static void distant_property(const scene *s, const mesh *m) {
    (void)s;
    aabb box = mesh_bounds(m);
    CHECK_DBL_GE(box.max[2], 1e7);
    CHECK_DBL_LE(box.min[2], 3.0);
}

/* random: within 10^3 of the origin times the odd scale (at most 10^4). */
static void random_property(const scene *s, const mesh *m) {
    aabb box = mesh_bounds(m);
    for (int k = 0; k < 3; ++k) {
        CHECK_DBL_GE(box.min[k], -1e8);
        CHECK_DBL_LE(box.max[k], 1e8);
    }
    CHECK_GE(s->n_lights, 1);
    CHECK_LE(s->n_lights, 3);
}

static const kind_case kinds[] = {
    {"room", "12", 12 + 2 * 12 * 11, true, room_property, false},
    {"far", "9", 2 * 9 * 9 + 32, true, far_property, false},
    {"slivers", "500", 500, true, slivers_property, false},
    {"coplanar", "403", 403, true, coplanar_property, false},
    {"hairball", "700", 700, true, hairball_property, false},
    {"axis", "7", 20 * 7, false, axis_property, false},
    {"far6", "9", 2 * 9 * 9 + 32, true, far6_property, false},
    {"contact", "9", 32 + 12 * 5 + 8 * 4, true, contact_property, false},
    {"nearlight", "5", 2 * 5 * 5 + 12, true, nearlight_property, false},
    {"sharedvert", "6", 2 * 6 * 6 + 4 * 6 + 2, true, sharedvert_property, false},
    {"scaledclose", "4", 2 * 4 * 4 + 12, true, scaledclose_property, false},
    {"coplanarcolor", "11", 2 * 11, true, coplanarcolor_property, false},
    {"smoothnormals", "5", 4 * 5 * 5, true, near_origin_property, true},
    {"distant", "3", 10 * 3 * 3 + 8, true, distant_property, false},
    {"deepunion", "17", 8 * 17 + 8, true, near_origin_property, false},
    /* 0: the count depends on the seed; generate's own count must match the parser's. */
    {"random", "6", 0, true, random_property, false},
};

/* Writes the scene and returns the triangle count generate printed (checked against the
 * kind's formula when it has one). */
static uint64_t generate(const kind_case *k, const char *seed, const char *path) {
    const char *args[] = {"generate", k->name, "-o", path, "--size", k->size, "--seed", seed, NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    const char *count = r.out ? strrchr(r.out, ',') : NULL;
    uint64_t printed = count ? strtoull(count + 1, NULL, 10) : 0;
    if (k->triangles) {
        char want[64];
        snprintf(want, sizeof want, "%llu triangles", (unsigned long long)k->triangles);
        CHECK_CONTAINS(r.out, want);
    }
    run_free(&r);
    return printed;
}

static void check_bvh_every_builder(const mesh *m) {
    static const bvh_builder builders[] = {BVH_BUILDER_MEDIAN, BVH_BUILDER_SWEEP,
                                           BVH_BUILDER_BINNED};
    for (size_t b = 0; b < 3; ++b) {
        bvh_build_config cfg;
        bvh_build_config_defaults(&cfg);
        cfg.builder = builders[b];
        bvh_tree *tree = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_build_mesh(m, &cfg, &tree, &err), &err);
        if (tree) {
            CHECK_OK(bvh_validate_mesh(tree, m, &err), &err);
        }
        bvh_destroy(tree);
    }
}

static void check_kind(const kind_case *k) {
    char path[600];
    snprintf(path, sizeof path, "%s/%s.pov", tmp_dir, k->name);
    uint64_t triangles = generate(k, "7", path);
    CHECK_GT(triangles, 0);
    char *text = slurp(path);
    CHECK(text && strncmp(text, header, strlen(header)) == 0);
    free(text);

    scene_warnings *w = NULL;
    CHECK_OK(scene_warnings_create(&w, NULL), NULL);
    scene *s = NULL;
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_parse_file(path, NULL, &s, w, &err), &err);
    if (s) {
        if (k->warns) {
            CHECK_GT(scene_warnings_total(w), 0);
        } else {
            CHECK_EQ(scene_warnings_total(w), 0);
        }
        CHECK(s->has_version && s->version == 3.7);
        CHECK(s->has_assumed_gamma && s->assumed_gamma == 1.0);
        CHECK(s->has_camera);
        CHECK_GE(s->n_lights, 1);
        CHECK_EQ(scene_count_triangles(s), triangles);
        CHECK_OK(scene_flatten(s, &m, NULL, &err), &err);
    }
    if (m) {
        CHECK_EQ(mesh_n_triangles(m), triangles);
        k->property(s, m);
        check_bvh_every_builder(m);
    }
    const char *build[] = {"build", path, "--json", NULL};
    json_t *j = run_json(build);
    CHECK_EQ(j ? get_int(j, "triangles") : -1, (long long)triangles);
    json_decref(j);
    mesh_destroy(m);
    scene_destroy(s);
    scene_warnings_destroy(w);
    remove(path);
}

static void test_every_kind(void) {
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; ++i) {
        int before = bo_test_failures;
        check_kind(&kinds[i]);
        if (bo_test_failures != before) {
            fprintf(stderr, "  (kind %s)\n", kinds[i].name);
        }
    }
}

static void test_same_seed_same_file(void) {
    char a[600], b[600];
    snprintf(a, sizeof a, "%s/a.pov", tmp_dir);
    snprintf(b, sizeof b, "%s/b.pov", tmp_dir);
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; ++i) {
        generate(&kinds[i], "42", a);
        generate(&kinds[i], "42", b);
        char *ta = slurp(a), *tb = slurp(b);
        CHECK(ta && tb && strcmp(ta, tb) == 0);
        free(tb);
        generate(&kinds[i], "43", b);
        tb = slurp(b);
        /* Only the header comment names the seed: compare what follows it. */
        const char *ba = ta ? strstr(ta, "camera") : NULL, *bb = tb ? strstr(tb, "camera") : NULL;
        CHECK(ba && bb);
        if (ba && bb) {
            CHECK_EQ(strcmp(ba, bb) != 0, kinds[i].random);
        }
        free(ta);
        free(tb);
    }
    remove(a);
    remove(b);
}

static void test_generate_usage(void) {
    enum { U = 2 };
    char out[600];
    snprintf(out, sizeof out, "%s/never.pov", tmp_dir);
    const char *unknown[] = {"generate", "teapot", "-o", out, NULL};
    expect_failure(unknown, U, "unknown KIND 'teapot'");
    const char *small[] = {"generate", "room", "-o", out, "--size", "2", NULL};
    expect_failure(small, U, "--size must be an integer in 3..2048, got '2'");
    const char *big[] = {"generate", "axis", "-o", out, "--size", "99999999", NULL};
    expect_failure(big, U, "--size must be an integer in 1..");
    const char *no_out[] = {"generate", "far", NULL};
    expect_failure(no_out, U, "missing -o SCENE.pov");
    const char *no_kind[] = {"generate", "-o", out, NULL};
    expect_failure(no_kind, U, "missing KIND");
    const char *seed[] = {"generate", "far", "-o", out, "--seed", "-1", NULL};
    expect_failure(seed, U, "--seed must be an integer");
    FILE *f = fopen(out, "rb");
    CHECK(f == NULL);
    if (f) {
        fclose(f);
    }
}

int main(int argc, char **argv) {
    if (!cli_run_setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_every_kind),
        BO_TEST(test_same_seed_same_file),
        BO_TEST(test_generate_usage),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    cli_run_teardown();
    return rc || bo_test_failures ? 1 : 0;
}
