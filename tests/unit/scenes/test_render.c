/* The renderer (core/render.h) on the three POV-Ray test scenes: the image does not depend
 * on the thread count or on the tree, every value is finite, lit and shadowed pixels
 * exist, and bad arguments are refused. Agreement with POV-Ray itself is checked by the
 * needs_povray tests of `bvhopt render`. */
#include "check.h"
#include "core/build.h"
#include "core/render.h"
#include "core/scene.h"
#include "scenes/scene_parse.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define W 96
#define H 72

static float *render_with(const scene *s, const mesh *m, bvh_builder builder, uint32_t threads,
                          render_stats *stats) {
    bo_error err;
    bo_error_clear(&err);
    bvh_build_config bc;
    bvh_build_config_defaults(&bc);
    bc.builder = builder;
    bvh_tree *tree = NULL;
    CHECK_OK(bvh_build_mesh(m, &bc, &tree, &err), &err);
    render_config rc;
    render_config_defaults(&rc);
    rc.width = W;
    rc.height = H;
    rc.n_threads = threads;
    render_scene *rs = NULL;
    CHECK_OK(render_scene_create(s, m, tree, &rc, &rs, stats, &err), &err);
    bvh_destroy(tree);
    float *img = malloc(sizeof(float) * 3 * W * H);
    CHECK(img != NULL);
    CHECK_OK(render_image(rs, &rc, img, stats, &err), &err);
    render_scene_destroy(rs);
    return img;
}

static void test_scene(const char *name, bool expect_shadows) {
    char path[4096];
    snprintf(path, sizeof path, "%s/scenes/files/%s", BO_SOURCE_DIR, name);
    bo_error err;
    bo_error_clear(&err);
    scene *s = NULL;
    CHECK_OK(scene_parse_file(path, NULL, &s, NULL, &err), &err);
    mesh *m = NULL;
    CHECK_OK(scene_flatten(s, &m, NULL, &err), &err);
    render_stats st1;
    memset(&st1, 0, sizeof st1);
    float *a = render_with(s, m, BVH_BUILDER_SWEEP, 1, &st1);
    float *b = render_with(s, m, BVH_BUILDER_SWEEP, 3, NULL);
    float *c = render_with(s, m, BVH_BUILDER_MEDIAN, 2, NULL);
    CHECK_EQ(memcmp(a, b, sizeof(float) * 3 * W * H), 0);
    CHECK_EQ(memcmp(a, c, sizeof(float) * 3 * W * H), 0);
    size_t n_bright = 0;
    for (size_t i = 0; i < 3u * W * H; ++i) {
        CHECK(isfinite(a[i]) && a[i] >= 0.0f);
        n_bright += a[i] > 0.05f;
    }
    CHECK_GT(n_bright, 100u);
    CHECK_EQ(st1.primary_rays, (uint64_t)W * H);
    CHECK_GT(st1.primary_hits, 0u);
    if (expect_shadows) {
        CHECK_GT(st1.shadow_rays, 0u);
        CHECK_GT(st1.shadow_blocked, 0u);
    }
    free(a);
    free(b);
    free(c);
    mesh_destroy(m);
    scene_destroy(s);
}

static void test_bad_args(void) {
    bo_error err;
    bo_error_clear(&err);
    render_config rc;
    render_config_defaults(&rc);
    rc.width = 0;
    float px[3];
    CHECK_EQ(render_image(NULL, &rc, px, NULL, &err), BO_ERR_INVALID_ARG);
}

static void test_scene_a(void) {
    test_scene("a_flat_mesh2_shadows.pov", true);
}
static void test_scene_b(void) {
    test_scene("b_smooth_triangles.pov", true);
}
static void test_scene_c(void) {
    test_scene("c_two_lights_transforms.pov", true);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_scene_a), BO_TEST(test_scene_b),
                                         BO_TEST(test_scene_c), BO_TEST(test_bad_args)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
