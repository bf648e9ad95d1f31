/* ray_sample.h: the sample's hits against a brute-force loop, its shadow rays, exact
 * prices on a hand-made scene, independence of the thread count and of the tree the
 * sample was made with, and extreme scales. */
#include "check.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/ray_sample.h"
#include "core/raycast.h"
#include "core/scene.h"
#include "soup.h"
#include "test_tree.h"

#include <math.h>

/* A scene holding only a camera (at `eye`, looking along +z, 4:3) and lights: the
 * sample reads nothing else of it. */
static scene *camera_scene(const double eye[3], double view_scale, const double (*lights)[3],
                           uint32_t n_lights) {
    scene *s = NULL;
    CHECK_OK(scene_create(&s, NULL), (bo_error *)NULL);
    scene_camera_defaults(&s->camera);
    for (int k = 0; k < 3; ++k) {
        s->camera.location[k] = eye[k];
        s->camera.direction[k] = k == 2 ? view_scale : 0.0;
        s->camera.up[k] = k == 1 ? view_scale : 0.0;
        s->camera.right[k] = k == 0 ? 1.33 * view_scale : 0.0;
    }
    s->has_camera = true;
    for (uint32_t l = 0; l < n_lights; ++l) {
        scene_light lt;
        memset(&lt, 0, sizeof lt);
        for (int k = 0; k < 3; ++k) {
            lt.position[k] = lights[l][k];
            lt.colour[k] = 1.0;
        }
        CHECK_OK(scene_add_light(s, &lt, NULL), (bo_error *)NULL);
    }
    return s;
}

/* The nearest hit of r over every triangle, as raycast.h defines it. */
static bool brute_hit(const mesh *m, const ray *r, double *t_out, uint32_t *tri) {
    bool any = false;
    double best = (double)INFINITY;
    for (uint32_t i = 0; i < mesh_n_triangles(m); ++i) {
        float v0[3], v1[3], v2[3];
        mesh_triangle(m, i, v0, v1, v2);
        ray_hit h;
        if (ray_triangle_intersect(r, v0, v1, v2, &h) && (double)h.t < best) {
            best = (double)h.t;
            *tri = i;
            any = true;
        }
    }
    *t_out = best;
    return any;
}

/* The camera rays of the sample, rebuilt here from ray_sample.h's description. */
static uint32_t brute_hits(const scene *s, const mesh *m, uint32_t w, uint32_t h, uint32_t stride) {
    scene_camera_view cv;
    CHECK_OK(scene_camera_resolve(&s->camera, &cv, NULL), (bo_error *)NULL);
    uint32_t hits = 0;
    /* The middle pixel of an axis shorter than half a stride. */
    uint32_t i0 = stride / 2 < w ? stride / 2 : w / 2, j0 = stride / 2 < h ? stride / 2 : h / 2;
    for (uint32_t j = j0; j < h; j += stride) {
        for (uint32_t i = i0; i < w; i += stride) {
            double sx = ((double)i + 0.5) / (double)w - 0.5;
            double sy = 0.5 - ((double)j + 0.5) / (double)h;
            double d[3], len = 0.0;
            for (int k = 0; k < 3; ++k) {
                d[k] = cv.direction[k] + sx * cv.right[k] + sy * cv.up[k];
                len += d[k] * d[k];
            }
            ray r;
            for (int k = 0; k < 3; ++k) {
                r.org[k] = (float)cv.location[k];
                r.dir[k] = (float)(d[k] / sqrt(len));
            }
            r.tmin = 1e-4f;
            r.tmax = INFINITY;
            double t;
            uint32_t tri;
            hits += brute_hit(m, &r, &t, &tri) ? 1u : 0u;
        }
    }
    return hits;
}

static ray_sample *sample_of(const scene *s, const mesh *m, const bvh_tree *t, uint32_t w,
                             uint32_t h, uint32_t stride, uint32_t threads) {
    ray_sample_config c;
    ray_sample_config_defaults(&c);
    c.width = w;
    c.height = h;
    c.stride = stride;
    c.n_threads = threads;
    ray_sample *rs = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(ray_sample_create(s, m, t, &c, &rs, &err), &err);
    return rs;
}

/* A soup in front of the camera: the sample's hits are the brute-force ones, for any
 * tree it is made with; the price is the same for 1, 2 and 3 threads; the end points
 * carry the hits and the shadow rays. */
static void test_hits_threads_and_trees(void) {
    mesh *m = soup_random(3000, 5, 40.0, 4.0);
    const double eye[3] = {20.0, 20.0, -30.0};
    const double lights[2][3] = {{60.0, 70.0, -10.0}, {-20.0, 50.0, 20.0}};
    scene *s = camera_scene(eye, 1.0, lights, 2);
    bvh_tree *med = test_build_tree(m, BVH_BUILDER_MEDIAN),
             *swp = test_build_tree(m, BVH_BUILDER_SWEEP);
    ray_sample *a = sample_of(s, m, med, 160, 120, 4, 1);
    ray_sample *b = sample_of(s, m, swp, 160, 120, 4, 3);
    CHECK_EQ(ray_sample_primary_count(a), 40 * 30);
    CHECK_EQ(ray_sample_hit_count(a), brute_hits(s, m, 160, 120, 4));
    CHECK_GT(ray_sample_hit_count(a), 100);
    CHECK_EQ(ray_sample_hit_count(b), ray_sample_hit_count(a));
    CHECK_EQ(ray_sample_shadow_count(b), ray_sample_shadow_count(a));
    CHECK_GT(ray_sample_shadow_count(a), ray_sample_hit_count(a) / 2);
    const float *xa, *wa, *xb, *wb;
    uint32_t na, nb;
    ray_sample_end_points(a, &xa, &wa, &na);
    ray_sample_end_points(b, &xb, &wb, &nb);
    CHECK_EQ(na, nb);
    CHECK(memcmp(xa, xb, sizeof(float) * 3 * na) == 0);
    double wsum = 0.0;
    for (uint32_t i = 0; i < na; ++i) {
        wsum += (double)wa[i];
    }
    /* Each hit weighs 1 + its shadow rays, each light its shadow rays. */
    CHECK_DBL_EQ(wsum, (double)ray_sample_hit_count(a) + 2.0 * ray_sample_shadow_count(a));
    ray_sample_cost c1, c2, c3, cs;
    CHECK_OK(ray_sample_cost_of(a, med, m, NULL, 1, &c1, NULL), (bo_error *)NULL);
    CHECK_OK(ray_sample_cost_of(a, med, m, NULL, 2, &c2, NULL), (bo_error *)NULL);
    CHECK_OK(ray_sample_cost_of(b, med, m, NULL, 3, &c3, NULL), (bo_error *)NULL);
    CHECK(memcmp(&c1, &c2, sizeof c1) == 0);
    CHECK(memcmp(&c1, &c3, sizeof c1) == 0);
    CHECK_OK(ray_sample_cost_of(a, swp, m, NULL, 2, &cs, NULL), (bo_error *)NULL);
    CHECK_DBL_GT(c1.primary, 3.0);
    CHECK_DBL_GT(cs.primary, 3.0);
    CHECK_DBL_GT(c1.shadow, 0.0);
    CHECK_NEAR(c1.total, c1.primary + c1.shadow * c1.n_shadow / (double)c1.n_primary,
               1e-9 * c1.total);
    /* A collapsed tree is priced too: fewer nodes, more triangles per leaf. */
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    CHECK_OK(bvh_collapse(swp, &cc, NULL), (bo_error *)NULL);
    ray_sample_cost cc1;
    CHECK_OK(ray_sample_cost_of(a, swp, m, NULL, 1, &cc1, NULL), (bo_error *)NULL);
    CHECK_LT(cc1.primary_nodes, cs.primary_nodes);
    CHECK_GT(cc1.primary_tris, cs.primary_tris);
    ray_sample_destroy(a);
    ray_sample_destroy(b);
    bvh_destroy(med);
    bvh_destroy(swp);
    scene_destroy(s);
    mesh_destroy(m);
}

/* Two triangles: A fills the view at z = 10, B lies far off to the side. Every camera
 * ray visits the root and tests A alone: C_T + C_I = 5. A light in front of A gives
 * every hit a shadow ray, which visits the root and no box (it leaves A's flat box at
 * once): 3. A light behind A gives none. */
static void test_exact_prices(void) {
    const float pos[18] = {-100, -100, 10, 100,  -100, 10, 0,    100, 10,
                           1000, 0,    10, 1001, 0,    10, 1000, 1,   10};
    const uint32_t idx[6] = {0, 1, 2, 3, 4, 5};
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, 6, idx, 2, &m, NULL), (bo_error *)NULL);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    const double eye[3] = {0.0, 0.0, 0.0};
    for (int behind = 0; behind < 2; ++behind) {
        const double light[1][3] = {{0.0, 0.0, behind ? 20.0 : 1.0}};
        scene *s = camera_scene(eye, 1.0, light, 1);
        ray_sample *rs = sample_of(s, m, t, 64, 48, 8, 1);
        CHECK_EQ(ray_sample_hit_count(rs), 8 * 6);
        CHECK_EQ(ray_sample_shadow_count(rs), behind ? 0u : 8u * 6u);
        ray_sample_cost c;
        CHECK_OK(ray_sample_cost_of(rs, t, m, NULL, 1, &c, NULL), (bo_error *)NULL);
        CHECK_DBL_EQ(c.primary, 5.0);
        CHECK_EQ(c.primary_nodes, 48);
        CHECK_EQ(c.primary_tris, 48);
        CHECK_DBL_EQ(c.shadow, behind ? 0.0 : 3.0);
        CHECK_DBL_EQ(c.total, behind ? 5.0 : 8.0);
        bvh_cost_params cp = {1.0, 10.0};
        CHECK_OK(ray_sample_cost_of(rs, t, m, &cp, 1, &c, NULL), (bo_error *)NULL);
        CHECK_DBL_EQ(c.primary, 11.0);
        ray_sample_destroy(rs);
        scene_destroy(s);
    }
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Tiny and huge scenes, and an axis-parallel camera ray (a 1 x 1 image looks exactly
 * along +z): the hits are the brute-force ones and nothing is NaN. */
static void test_extreme_scales_and_axis_rays(void) {
    const double scales[3] = {1e-30, 1.0, 1e30};
    for (int si = 0; si < 3; ++si) {
        double sc = scales[si];
        mesh *m = soup_scaled(2000, 17, sc);
        const double eye[3] = {0.5 * sc, 0.5 * sc, -1.0 * sc};
        const double light[1][3] = {{0.5 * sc, 2.0 * sc, -1.0 * sc}};
        scene *s = camera_scene(eye, sc, light, 1);
        bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
        const uint32_t sizes[2][2] = {{96, 72}, {1, 1}};
        for (int z = 0; z < 2; ++z) {
            ray_sample *rs = sample_of(s, m, t, sizes[z][0], sizes[z][1], 4, 2);
            CHECK_EQ(ray_sample_hit_count(rs), brute_hits(s, m, sizes[z][0], sizes[z][1], 4));
            ray_sample_cost c;
            CHECK_OK(ray_sample_cost_of(rs, t, m, NULL, 1, &c, NULL), (bo_error *)NULL);
            CHECK(isfinite(c.total));
            CHECK_DBL_GE(c.primary, 3.0);
            ray_sample_destroy(rs);
        }
        bvh_destroy(t);
        scene_destroy(s);
        mesh_destroy(m);
    }
}

/* Bad calls fail with the statuses ray_sample.h names. */
static void test_bad_input(void) {
    mesh *m = soup_random(50, 3, 10.0, 1.0), *other = soup_random(40, 4, 10.0, 1.0);
    const double eye[3] = {5.0, 5.0, -20.0};
    scene *s = camera_scene(eye, 1.0, NULL, 0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    ray_sample_config c;
    ray_sample_config_defaults(&c);
    ray_sample *rs = NULL;
    c.stride = 0;
    CHECK_EQ(ray_sample_create(s, m, t, &c, &rs, NULL), BO_ERR_INVALID_ARG);
    ray_sample_config_defaults(&c);
    c.n_threads = 2000;
    CHECK_EQ(ray_sample_create(s, m, t, &c, &rs, NULL), BO_ERR_LIMIT);
    CHECK_EQ(ray_sample_create(s, other, t, NULL, &rs, NULL), BO_ERR_INVALID_ARG);
    CHECK(rs == NULL);
    CHECK_OK(ray_sample_create(s, m, t, NULL, &rs, NULL), (bo_error *)NULL);
    CHECK_EQ(ray_sample_shadow_count(rs), 0); /* no lights */
    ray_sample_cost cost;
    CHECK_EQ(ray_sample_cost_of(rs, t, other, NULL, 1, &cost, NULL), BO_ERR_INVALID_ARG);
    ray_sample_destroy(rs);
    ray_sample_destroy(NULL);
    bvh_destroy(t);
    scene_destroy(s);
    mesh_destroy(m);
    mesh_destroy(other);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_hits_threads_and_trees), BO_TEST(test_exact_prices),
        BO_TEST(test_extreme_scales_and_axis_rays), BO_TEST(test_bad_input)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
