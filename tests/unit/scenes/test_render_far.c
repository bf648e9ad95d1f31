/* The renderer on geometry far from the origin (issue: shadow acne, and geometry the
 * camera never sees changing the image). Rays start in double precision (shadow rays at
 * the hit point itself, as POV-Ray starts them), so the image must not depend on the base
 * point the renderer moves the scene by: adding unseen vertices that move that point
 * (a few, and enough to move it by 2e5) leaves every pixel bit-identical. And a lit
 * surface facing the light is not speckled by its own shadow. */
#include "check.h"
#include "core/build.h"
#include "core/render.h"
#include "core/scene.h"
#include "scenes/scene_parse.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 120
#define H 90
#define FAR_X 200000.0
#define FAR_Z 300000.0

/* A bumpy 16x16 terrain and three pyramids near (ox, 0, oz), lit from above; with
 * n_hidden > 0, a mesh of n_hidden vertices at the origin, far out of view. Every
 * coordinate is a multiple of 1/64, exact in float at 2e5 as at 0, so the scene at
 * (FAR_X, FAR_Z) is the one at (0, 0) moved, to the bit. */
static double q64(double v) {
    return rint(v * 64.0) / 64.0;
}

static char *scene_at(double ox, double oz, uint32_t n_hidden) {
    size_t cap = 1u << 20, n = 0;
    char *t = malloc(cap);
#define PUT(...) (n += (size_t)snprintf(t + n, cap - n, __VA_ARGS__))
    PUT("#version 3.7;\ncamera { location <%.6f, 6, %.6f> look_at <%.6f, 0, %.6f> angle 50 }\n",
        ox - 9.0, oz - 12.0, ox, oz);
    PUT("light_source { <%.6f, 30, %.6f> color rgb 1 }\n", ox - 20.0, oz - 5.0);
    PUT("mesh2 { vertex_vectors { %d", 17 * 17);
    for (int j = 0; j <= 16; ++j) {
        for (int i = 0; i <= 16; ++i) {
            double h = q64(0.4 * sin(0.9 * i) * cos(0.7 * j));
            PUT(", <%.6f, %.6f, %.6f>", ox - 8.0 + i, h, oz - 8.0 + j);
        }
    }
    PUT(" } face_indices { %d", 2 * 16 * 16);
    for (int j = 0; j < 16; ++j) {
        for (int i = 0; i < 16; ++i) {
            int a = j * 17 + i;
            PUT(", <%d, %d, %d>, <%d, %d, %d>", a, a + 1, a + 18, a, a + 18, a + 17);
        }
    }
    PUT(" } pigment { color rgb <0.5, 0.8, 0.4> } }\n");
    for (int p = 0; p < 3; ++p) {
        double cx = ox - 3.0 + 3.0 * p, cz = oz - 1.0 + p, top = 1.5;
        PUT("mesh2 { vertex_vectors { 5, <%.6f, 0.625, %.6f>, <%.6f, 0.625, %.6f>,"
            " <%.6f, 0.625, %.6f>, <%.6f, 0.625, %.6f>, <%.6f, %.6f, %.6f> }"
            " face_indices { 4, <0,1,4>, <1,2,4>, <2,3,4>, <3,0,4> }"
            " pigment { color rgb 1 } }\n",
            cx - 0.75, cz - 0.75, cx + 0.75, cz - 0.75, cx + 0.75, cz + 0.75, cx - 0.75, cz + 0.75,
            cx, 0.625 + top, cz);
    }
    if (n_hidden > 0) {
        PUT("mesh2 { vertex_vectors { %u", n_hidden);
        for (uint32_t v = 0; v < n_hidden; ++v) {
            PUT(", <%u, %u, %u>", v % 3, (v / 3) % 3, v / 9);
        }
        PUT(" } face_indices { 1, <0, 1, 2> } pigment { color rgb 1 } }\n");
    }
#undef PUT
    return t;
}

static char *far_scene(uint32_t n_hidden) {
    return scene_at(FAR_X, FAR_Z, n_hidden);
}

static float *render_text(const char *text, uint32_t threads) {
    bo_error err;
    bo_error_clear(&err);
    scene *s = NULL;
    CHECK_OK(scene_parse_string(text, strlen(text), "far.pov", NULL, &s, NULL, &err), &err);
    mesh *m = NULL;
    CHECK_OK(scene_flatten(s, &m, NULL, &err), &err);
    bvh_build_config bc;
    bvh_build_config_defaults(&bc);
    bvh_tree *tree = NULL;
    CHECK_OK(bvh_build_mesh(m, &bc, &tree, &err), &err);
    render_config rc;
    render_config_defaults(&rc);
    rc.width = W;
    rc.height = H;
    rc.n_threads = threads;
    render_scene *rs = NULL;
    CHECK_OK(render_scene_create(s, m, tree, &rc, &rs, NULL, &err), &err);
    float *img = calloc(3u * W * H, sizeof *img);
    CHECK_OK(render_image(rs, &rc, img, NULL, &err), &err);
    render_scene_destroy(rs);
    bvh_destroy(tree);
    mesh_destroy(m);
    scene_destroy(s);
    return img;
}

static void test_unseen_vertices_change_nothing(void) {
    char *plain = far_scene(0);
    float *a = render_text(plain, 2);
    static const uint32_t hidden[] = {12, 700}; /* the median moves a little; by 2e5 */
    for (size_t k = 0; k < sizeof hidden / sizeof hidden[0]; ++k) {
        char *more = far_scene(hidden[k]);
        float *b = render_text(more, 2);
        size_t differ = 0;
        for (size_t i = 0; i < 3u * W * H; ++i) {
            differ += a[i] != b[i];
        }
        if (differ != 0) {
            fprintf(stderr, "%u unseen vertices changed %zu channel values\n", hidden[k], differ);
        }
        CHECK_EQ(differ, 0u);
        free(b);
        free(more);
    }
    free(a);
    free(plain);
}

/* 2e5 away from where the renderer moves the scene (700 unseen vertices at the origin
 * pin its base point there), the scene renders as the same scene at the origin does:
 * shadow rays start at the hit point in double, so no self-shadowing specks. At most a
 * pixel or two may differ, where a shadow ray grazes an edge and the two hit points
 * differ in their last bits. */
static void test_no_acne_far_away(void) {
    char *far = scene_at(FAR_X, FAR_Z, 700), *near = scene_at(0.0, 0.0, 0);
    float *a = render_text(far, 1), *b = render_text(near, 1);
    size_t differ = 0, lit = 0;
    for (size_t i = 0; i < (size_t)W * H; ++i) {
        bool same = a[3 * i] == b[3 * i] && a[3 * i + 1] == b[3 * i + 1] &&
                    a[3 * i + 2] == b[3 * i + 2];
        differ += !same;
        lit += b[3 * i + 1] > 0.35f;
    }
    if (differ > 2) {
        fprintf(stderr, "%zu pixels differ between the scene at 2e5 and at the origin\n", differ);
    }
    CHECK_LE(differ, 2u);
    CHECK_GT(lit, 1000u); /* the comparison covers a lit, shadowed scene */
    free(a);
    free(b);
    free(far);
    free(near);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_unseen_vertices_change_nothing),
                                         BO_TEST(test_no_acne_far_away)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
