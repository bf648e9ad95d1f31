/* Re-tracing chosen pixels (render_image_pixels) and the pixel inspector
 * (render_inspect_pixel), in both triangle tests: the same values as the full render,
 * nothing else written, a record whose colour terms add up to the pixel, blockers that
 * lie on the shadow ray, and ties counted on coplanar faces. */
#include "check.h"
#include "core/build.h"
#include "core/render.h"
#include "core/scene.h"
#include "parse_util.h"
#include "scenes/scene_parse.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define W 64
#define H 48

typedef struct fixture {
    scene *s;
    mesh *m;
    render_scene *rs;
    render_config rc;
} fixture;

static void fixture_open(fixture *f, scene *s, render_intersect mode) {
    bo_error err;
    bo_error_clear(&err);
    memset(f, 0, sizeof *f);
    f->s = s;
    CHECK_OK(scene_flatten(s, &f->m, NULL, &err), &err);
    bvh_build_config bc;
    bvh_build_config_defaults(&bc);
    bvh_tree *tree = NULL;
    CHECK_OK(bvh_build_mesh(f->m, &bc, &tree, &err), &err);
    render_config_defaults(&f->rc);
    f->rc.width = W;
    f->rc.height = H;
    f->rc.n_threads = 2;
    f->rc.intersect = mode;
    CHECK_OK(render_scene_create(s, f->m, tree, &f->rc, &f->rs, NULL, &err), &err);
    bvh_destroy(tree);
}

static void fixture_close(fixture *f) {
    render_scene_destroy(f->rs);
    mesh_destroy(f->m);
    scene_destroy(f->s);
}

static scene *load(const char *name) {
    char path[4096];
    snprintf(path, sizeof path, "%s/scenes/files/%s", BO_SOURCE_DIR, name);
    bo_error err;
    bo_error_clear(&err);
    scene *s = NULL;
    CHECK_OK(scene_parse_file(path, NULL, &s, NULL, &err), &err);
    return s;
}

static float *full_render(const fixture *f) {
    bo_error err;
    bo_error_clear(&err);
    float *img = malloc(sizeof(float) * 3 * W * H);
    CHECK(img != NULL);
    CHECK_OK(render_image(f->rs, &f->rc, img, NULL, &err), &err);
    return img;
}

/* Listed pixels get the full render's values; pixels of blocks not listed stay as they
 * were. */
static void check_pixels(const fixture *f) {
    float *full = full_render(f);
    float *part = malloc(sizeof(float) * 3 * W * H);
    CHECK(part != NULL);
    for (size_t i = 0; i < 3u * W * H; ++i) {
        part[i] = -7.0f;
    }
    /* Pixels in 3 of the 4 blocks (64 x 48 has 2 x 2), out of order, one twice. */
    uint32_t list[] = {40 * W + 5, 3 * W + 33, 40 * W + 5, 31 * W + 63, 0};
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(render_image_pixels(f->rs, &f->rc, list, 5, part, NULL, &err), &err);
    for (uint32_t y = 0; y < H; ++y) {
        for (uint32_t x = 0; x < W; ++x) {
            size_t i = 3 * ((size_t)y * W + x);
            bool listed = false; /* the pixel's block holds a listed pixel */
            for (size_t k = 0; k < sizeof list / sizeof list[0]; ++k) {
                uint32_t lx = list[k] % W, ly = list[k] / W;
                listed = listed || (lx / 32 == x / 32 && ly / 32 == y / 32);
            }
            if (listed) {
                CHECK_EQ(memcmp(part + i, full + i, 3 * sizeof(float)), 0);
            } else {
                CHECK_DBL_EQ(part[i], -7.0);
            }
        }
    }
    uint32_t bad = W * H;
    CHECK_EQ(render_image_pixels(f->rs, &f->rc, &bad, 1, part, NULL, &err), BO_ERR_INVALID_ARG);
    free(part);
    free(full);
}

/* Every pixel's record: its rgb is the render's, the ray and the hit agree, and the
 * terms add up to the pixel. Returns the number of blocked lights seen. */
static uint32_t check_probes(const fixture *f) {
    float *full = full_render(f);
    uint32_t n_blocked = 0, n_hits = 0;
    bo_error err;
    bo_error_clear(&err);
    for (uint32_t y = 0; y < H; y += 3) {
        for (uint32_t x = 0; x < W; x += 3) {
            render_pixel_probe p;
            CHECK_OK(render_inspect_pixel(f->rs, &f->rc, x, y, &p, &err), &err);
            const float *px = full + 3 * ((size_t)y * W + x);
            CHECK_EQ(memcmp(p.rgb, px, sizeof p.rgb), 0);
            CHECK_EQ(p.x, x);
            CHECK_EQ(p.y, y);
            CHECK_EQ(p.n_lights, f->s->n_lights);
            if (!p.hit) {
                uint32_t n_same = 7;
                CHECK_OK(render_pixel_ties(f->rs, &f->rc, x, y, &n_same, &err), &err);
                CHECK_EQ(n_same, 0u);
                CHECK_EQ(p.triangle, RENDER_NONE);
                render_pixel_probe_release(&p);
                continue;
            }
            ++n_hits;
            CHECK_LT(p.triangle, mesh_n_triangles(f->m));
            CHECK_LT(p.object, f->s->n_objects);
            CHECK_GE(p.n_same_depth, 1u);
            uint32_t n_same = 0;
            CHECK_OK(render_pixel_ties(f->rs, &f->rc, x, y, &n_same, &err), &err);
            CHECK_EQ(n_same, p.n_same_depth);
            CHECK_DBL_GT(p.depth, 0.0);
            double dn = 0.0, nn = 0.0;
            for (int k = 0; k < 3; ++k) {
                CHECK_NEAR(p.point[k], p.origin[k] + p.depth * p.dir[k],
                               1e-9 * (1.0 + p.depth));
                dn += p.normal[k] * p.dir[k];
                nn += p.normal[k] * p.normal[k];
            }
            CHECK_NEAR(nn, 1.0, 1e-12);
            CHECK(dn <= 0.0);
            double sum[3] = {p.ambient[0], p.ambient[1], p.ambient[2]};
            for (uint32_t l = 0; l < p.n_lights; ++l) {
                const render_light_probe *lp = &p.lights[l];
                if (lp->blocked) {
                    ++n_blocked;
                    CHECK_LT(lp->blocker_object, f->s->n_objects);
                    CHECK_LT(lp->blocker_triangle, mesh_n_triangles(f->m));
                    CHECK_DBL_GT(lp->blocker_depth, 1e-4);
                    CHECK(lp->blocker_depth < lp->dist);
                    CHECK_DBL_EQ(lp->diffuse[0] + lp->diffuse[1] + lp->diffuse[2], 0.0);
                } else {
                    CHECK_EQ(lp->blocker_object, RENDER_NONE);
                }
                for (int k = 0; k < 3; ++k) { /* in the renderer's order */
                    sum[k] += lp->diffuse[k];
                    sum[k] += lp->phong[k];
                    sum[k] += lp->specular[k];
                }
            }
            for (int k = 0; k < 3; ++k) {
                volatile float v = (float)sum[k]; /* rounded to float, as the image is */
                CHECK_DBL_EQ(v, px[k]);
            }
            render_pixel_probe_release(&p);
        }
    }
    CHECK_GT(n_hits, 50u);
    render_pixel_probe p;
    CHECK_EQ(render_inspect_pixel(f->rs, &f->rc, W, 0, &p, &err), BO_ERR_INVALID_ARG);
    free(full);
    return n_blocked;
}

static void test_scene_files(void) {
    const char *names[] = {"a_flat_mesh2_shadows.pov", "b_smooth_triangles.pov",
                           "c_two_lights_transforms.pov"};
    for (int mode = 0; mode < 2; ++mode) {
        uint32_t blocked = 0;
        for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
            fixture f;
            fixture_open(&f, load(names[i]), mode ? RENDER_INTERSECT_POVRAY
                                                  : RENDER_INTERSECT_WATERTIGHT);
            check_pixels(&f);
            blocked += check_probes(&f);
            fixture_close(&f);
        }
        CHECK_GT(blocked, 10u);
    }
}

/* Two coplanar triangles of different colours: a tie at the middle; one alone: none. */
static void test_ties(void) {
    const char *base = "#version 3.7;\n"
                       "camera { location <0.1, 0.2, -5> look_at <0.1, 0.2, 0> }\n"
                       "light_source { <0, 5, -5> color rgb 1 }\n"
                       "triangle { <-2,-2,0>, <2,-2,0>, <0,2,0> pigment { color rgb <1,0,0> } }\n";
    char two[1024];
    snprintf(two, sizeof two, "%s%s", base,
             "triangle { <-2.5,-2,0>, <2.5,-2,0>, <0,2.5,0> pigment { color rgb <0,1,0> } }\n");
    for (int mode = 0; mode < 2; ++mode) {
        render_intersect m = mode ? RENDER_INTERSECT_POVRAY : RENDER_INTERSECT_WATERTIGHT;
        for (int k = 0; k < 2; ++k) {
            fixture f;
            fixture_open(&f, parse_ok(k ? two : base, NULL, NULL), m);
            render_pixel_probe p;
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(render_inspect_pixel(f.rs, &f.rc, W / 2, H / 2, &p, &err), &err);
            CHECK(p.hit);
            CHECK_NEAR(p.depth, 5.0, 1e-3);
            CHECK_EQ(p.n_same_depth, k ? 2u : 1u);
            render_pixel_probe_release(&p);
            fixture_close(&f);
        }
    }
}

/* render_config.povray_cache_order: one thread in block order whatever n_threads says,
 * so 1 and 3 threads give the same image; it can differ from the per-block cache only
 * through the cache, never in the hits (primary hit counts equal). */
static void test_povray_cache_order(void) {
    for (int mode = 0; mode < 2; ++mode) {
        fixture f;
        fixture_open(&f, load("c_two_lights_transforms.pov"),
                     mode ? RENDER_INTERSECT_POVRAY : RENDER_INTERSECT_WATERTIGHT);
        float *img[2];
        render_stats st[2];
        bo_error err;
        bo_error_clear(&err);
        for (int k = 0; k < 2; ++k) {
            render_config rc = f.rc;
            rc.povray_cache_order = true;
            rc.n_threads = k ? 3 : 1;
            img[k] = malloc(sizeof(float) * 3 * W * H);
            memset(&st[k], 0, sizeof st[k]);
            CHECK_OK(render_image(f.rs, &rc, img[k], &st[k], &err), &err);
        }
        CHECK_EQ(memcmp(img[0], img[1], sizeof(float) * 3 * W * H), 0);
        render_stats plain;
        memset(&plain, 0, sizeof plain);
        float *p = malloc(sizeof(float) * 3 * W * H);
        CHECK_OK(render_image(f.rs, &f.rc, p, &plain, &err), &err);
        CHECK_EQ(plain.primary_hits, st[0].primary_hits);
        free(p);
        free(img[0]);
        free(img[1]);
        fixture_close(&f);
    }
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_scene_files), BO_TEST(test_ties),
                                         BO_TEST(test_povray_cache_order)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
