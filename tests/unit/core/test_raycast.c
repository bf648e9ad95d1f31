/* The raycaster: closest hits equal a brute-force loop over every triangle (bit for bit:
 * t, barycentrics and id) on many scenes, trees and ray kinds; the triangle test against
 * an independent double-precision Moller-Trumbore; watertightness on closed meshes;
 * any-hit against closest-hit; batches identical for any thread count; deep trees. */
#include "bvh_internal.h"
#include "caterpillar.h"
#include "check.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/optimize.h"
#include "core/raycast.h"
#include "raycast_internal.h"
#include "soup.h"
#include "test_tree.h"

#include <float.h>

/* ---- helpers ---------------------------------------------------------------------- */

/* The trees every scene is checked on: each builder, optimized, collapsed. */
#define N_TREES 6
static const char *const tree_names[N_TREES] = {
    "sweep", "median", "binned", "sweep+collapse", "median+optimize", "median+opt+collapse"};

static bvh_tree *make_tree(const mesh *m, int which) {
    static const bvh_builder builders[N_TREES] = {BVH_BUILDER_SWEEP,  BVH_BUILDER_MEDIAN,
                                                  BVH_BUILDER_BINNED, BVH_BUILDER_SWEEP,
                                                  BVH_BUILDER_MEDIAN, BVH_BUILDER_MEDIAN};
    bvh_tree *t = test_build_tree(m, builders[which]);
    if (!t) {
        return NULL;
    }
    bo_error err;
    bo_error_clear(&err);
    if (which >= 4) {
        bvh_optimize_config c;
        bvh_optimize_config_defaults(&c);
        c.max_batches = 30;
        CHECK_OK(bvh_optimize(t, &c, NULL, NULL, &err), &err);
    }
    if (which == 3 || which == 5) {
        CHECK_OK(bvh_collapse(t, NULL, &err), &err);
    }
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    return t;
}

/* Every case runs for every node width, and width 8 for every instruction set this CPU
 * has (main). */
static uint32_t g_width = 4;
static ray_isa g_isa = RAY_ISA_AUTO;

static ray_bvh *flatten(const bvh_tree *t, const mesh *m) {
    ray_bvh_config cfg;
    ray_bvh_config_defaults(&cfg);
    cfg.width = g_width;
    cfg.isa = g_isa;
    ray_bvh *rb = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(ray_bvh_create(t, m, &cfg, &rb, &err), &err);
    if (rb) {
        ray_bvh_info info;
        ray_bvh_get_info(rb, &info);
        CHECK_EQ(info.width, g_width);
        if (g_width == 8 && g_isa != RAY_ISA_AUTO) {
            CHECK_LE(info.isa, g_isa); /* capped, never above what was asked */
        }
    }
    return rb;
}

/* The reference: every triangle through ray_triangle_intersect, smallest t, then id. */
static bool brute_closest(const mesh *m, const ray *r, ray_hit *best) {
    best->t = INFINITY;
    best->u = best->v = 0.0f;
    best->prim_idx = RAY_NO_HIT;
    for (uint32_t i = 0; i < mesh_n_triangles(m); ++i) {
        float a[3], b[3], c[3];
        mesh_triangle(m, i, a, b, c);
        ray_hit h;
        if (ray_triangle_intersect(r, a, b, c, &h) && h.t < best->t) {
            *best = h;
            best->prim_idx = i; /* ids ascend, so equal t keeps the lower id */
        }
    }
    return best->prim_idx != RAY_NO_HIT;
}

static bool same_hit(const ray_hit *a, const ray_hit *b) {
    return a->prim_idx == b->prim_idx && memcmp(&a->t, &b->t, sizeof a->t) == 0 &&
           memcmp(&a->u, &b->u, sizeof a->u) == 0 && memcmp(&a->v, &b->v, sizeof a->v) == 0;
}

static void normalize3(double d[3]) {
    double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; ++k) {
        d[k] /= l;
    }
}

static ray make_ray(const double o[3], const double d[3]) {
    ray r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = (float)o[k];
        r.dir[k] = (float)d[k];
    }
    r.tmin = 0.0f;
    r.tmax = INFINITY;
    return r;
}

/* Rays of several kinds around box b: random; axis-parallel (with +-0 in the other
 * components); starting exactly on a face of a node box of t, some lying in the face's
 * plane; from one triangle corner through another. */
static ray gen_ray(const mesh *m, const bvh_tree *t, const aabb *b, uint64_t *s, int kind) {
    double o[3], d[3], ext[3];
    for (int k = 0; k < 3; ++k) {
        ext[k] = (double)b->max[k] - (double)b->min[k];
    }
    /* A flat box: its zero extents borrow the largest, so rays still spread around it. */
    double widest = fmax(fmax(ext[0], ext[1]), ext[2]);
    for (int k = 0; k < 3; ++k) {
        if (ext[k] == 0.0) {
            ext[k] = widest;
        }
        o[k] = (double)b->min[k] + (bo_test_rand01(s) * 1.4 - 0.2) * ext[k];
        d[k] = bo_test_rand01(s) * 2 - 1;
    }
    switch (kind) {
        case 0:
            break;
        case 1: { /* axis-parallel */
            int a = (int)(bo_test_rand_u64(s) % 3);
            for (int k = 0; k < 3; ++k) {
                d[k] = (bo_test_rand_u64(s) & 1) ? -0.0 : 0.0;
            }
            d[a] = (bo_test_rand_u64(s) & 1) ? -1.0 : 1.0;
            break;
        }
        case 2: { /* on a face of a node's box */
            uint32_t n = (uint32_t)(bo_test_rand_u64(s) % bvh_n_nodes(t));
            aabb nb = bvh_node_box(t, n);
            int a = (int)(bo_test_rand_u64(s) % 3);
            for (int k = 0; k < 3; ++k) {
                o[k] =
                    (double)nb.min[k] + bo_test_rand01(s) * ((double)nb.max[k] - (double)nb.min[k]);
            }
            o[a] = (bo_test_rand_u64(s) & 1) ? (double)nb.min[a] : (double)nb.max[a];
            if (bo_test_rand_u64(s) & 1) {
                d[a] = 0.0; /* in the face's plane: 0 * inf in the slab test */
            }
            if (bo_test_rand_u64(s) % 3 == 0) {
                int a2 = (a + 1) % 3;
                d[a2] = 0.0;
            }
            break;
        }
        default: { /* corner to corner */
            uint32_t n = mesh_n_triangles(m);
            float p[3][3], q[3][3];
            mesh_triangle(m, (uint32_t)(bo_test_rand_u64(s) % n), p[0], p[1], p[2]);
            mesh_triangle(m, (uint32_t)(bo_test_rand_u64(s) % n), q[0], q[1], q[2]);
            int i = (int)(bo_test_rand_u64(s) % 3), j = (int)(bo_test_rand_u64(s) % 3);
            for (int k = 0; k < 3; ++k) {
                o[k] = (double)p[i][k];
                d[k] = (double)q[j][k] - (double)p[i][k];
            }
            if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0) {
                d[2] = 1.0;
            }
            break;
        }
    }
    if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0) {
        d[0] = 1.0;
    }
    normalize3(d);
    return make_ray(o, d);
}

typedef struct cmp_stats {
    int rays, hits, mismatches, any_mismatches;
} cmp_stats;

/* Every tree of the scene against the brute force, closest and any hit. */
/* check_scene's rays have their directions multiplied by this (1: unit directions). */
static float g_dir_scale = 1.0f;

static void check_scene(const char *name, const mesh *m, int n_rays, uint64_t seed) {
    aabb b = mesh_bounds(m);
    ray *rays = malloc(sizeof *rays * (size_t)n_rays);
    ray_hit *ref = malloc(sizeof *ref * (size_t)n_rays);
    bvh_tree *t0 = make_tree(m, 0);
    uint64_t s = seed;
    int ref_hits = 0;
    for (int i = 0; i < n_rays; ++i) {
        rays[i] = gen_ray(m, t0, &b, &s, i % 4);
        for (int k = 0; k < 3; ++k) {
            rays[i].dir[k] *= g_dir_scale;
        }
        ref_hits += brute_closest(m, &rays[i], &ref[i]);
    }
    for (int w = 0; w < N_TREES; ++w) {
        bvh_tree *t = w == 0 ? t0 : make_tree(m, w);
        ray_bvh *rb = flatten(t, m);
        if (!rb) {
            continue;
        }
        cmp_stats st = {0, 0, 0, 0};
        for (int i = 0; i < n_rays; ++i) {
            ray_hit h;
            bool hit = ray_bvh_intersect(rb, &rays[i], &h, NULL);
            st.rays++;
            st.hits += hit;
            if (hit != (ref[i].prim_idx != RAY_NO_HIT) || !same_hit(&h, &ref[i])) {
                if (st.mismatches++ < 3) {
                    fprintf(stderr, "  %s/%s ray %d: got %u t=%.9g, want %u t=%.9g\n", name,
                            tree_names[w], i, h.prim_idx, (double)h.t, ref[i].prim_idx,
                            (double)ref[i].t);
                }
            }
            CHECK(!isnan(h.t) && !isnan(h.u) && !isnan(h.v));
            if (ray_bvh_occluded(rb, &rays[i], NULL) != hit) {
                st.any_mismatches++;
            }
        }
        CHECK_EQ(st.mismatches, 0);
        CHECK_EQ(st.any_mismatches, 0);
        CHECK_EQ(st.hits, ref_hits);
        ray_bvh_destroy(rb);
        if (w != 0) {
            bvh_destroy(t);
        }
    }
    /* A test that cannot fail is no test: the rays must hit something. */
    CHECK_GT(ref_hits, n_rays / 20);
    bvh_destroy(t0);
    free(ref);
    free(rays);
}

/* ---- closest hit against brute force ---------------------------------------------- */

static void test_random_soups(void) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
        mesh *m = soup_random(600 * (uint32_t)seed, seed, 20.0, 2.0);
        check_scene("soup", m, 1500, seed * 77);
        mesh_destroy(m);
    }
    mesh *dense = soup_random(3000, 9, 10.0, 1.5);
    check_scene("dense", dense, 1500, 5);
    mesh_destroy(dense);
}

static void test_grids_and_flat(void) {
    mesh *g = soup_grid(30, 1.0, 0.0); /* flat, axis-aligned, shared edges */
    check_scene("grid", g, 2000, 11);
    mesh_destroy(g);
    mesh *g2 = soup_grid(20, 0.37, -3.1); /* not on integer coordinates */
    check_scene("grid2", g2, 2000, 12);
    mesh_destroy(g2);
    mesh *st = soup_stadium(1000, 13);
    check_scene("stadium", st, 2000, 14);
    mesh_destroy(st);
    mesh *cen = soup_one_centroid(300, 15); /* all in the plane z = 0, nested */
    check_scene("centroid", cen, 1500, 16);
    mesh_destroy(cen);
}

static void test_extreme_scales(void) {
    const double scales[4] = {1e30, 1e-30, 1e15, 1e-15};
    for (int i = 0; i < 4; ++i) {
        mesh *m = soup_scaled(1500, 20 + (uint64_t)i, scales[i]);
        check_scene("scaled", m, 1500, 30 + (uint64_t)i);
        mesh_destroy(m);
    }
    /* Directions as small as the coordinates (a direction taken between two points of
     * the 1e-30 soup): components below 2^-126, whose reciprocals overflow, made the
     * box tests cull boxes the ray enters (ray__box_dir_scale); 1e-38 takes some into
     * the subnormals. */
    const float dir_scales[2] = {1e-30f, 1e-38f};
    for (int i = 0; i < 2; ++i) {
        mesh *m = soup_scaled(1500, 21, 1e-30);
        g_dir_scale = dir_scales[i];
        check_scene("tiny directions", m, 1500, 31 + (uint64_t)i);
        g_dir_scale = 1.0f;
        mesh_destroy(m);
    }
    /* Far from the origin: a soup of size 20 around 1e5. */
    mesh *base = soup_random(1500, 40, 20.0, 2.0);
    uint32_t nv = mesh_n_vertices(base);
    float *pos = malloc(sizeof(float) * 3 * nv);
    for (uint32_t i = 0; i < 3 * nv; ++i) {
        pos[i] = mesh_positions(base)[i] + 1e5f;
    }
    mesh *far = NULL;
    CHECK_OK(mesh_create(pos, nv, mesh_indices(base), mesh_n_triangles(base), &far, NULL),
             (bo_error *)NULL);
    check_scene("far", far, 1500, 41);
    mesh_destroy(far);
    mesh_destroy(base);
    free(pos);
}

/* ---- the triangle test against double Moller-Trumbore ----------------------------- */

/* Returns t (or INFINITY) and the barycentrics, in double. */
static double moller(const double o[3], const double d[3], const float *a, const float *b,
                     const float *c, double *u_out, double *v_out) {
    double e1[3], e2[3], p[3], q[3], s[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)b[k] - (double)a[k];
        e2[k] = (double)c[k] - (double)a[k];
        s[k] = o[k] - (double)a[k];
    }
    p[0] = d[1] * e2[2] - d[2] * e2[1];
    p[1] = d[2] * e2[0] - d[0] * e2[2];
    p[2] = d[0] * e2[1] - d[1] * e2[0];
    double det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
    if (det == 0.0) {
        return (double)INFINITY;
    }
    double u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) / det;
    q[0] = s[1] * e1[2] - s[2] * e1[1];
    q[1] = s[2] * e1[0] - s[0] * e1[2];
    q[2] = s[0] * e1[1] - s[1] * e1[0];
    double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
    double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
    *u_out = u;
    *v_out = v;
    if (u < 0.0 || v < 0.0 || u + v > 1.0 || t < 0.0) {
        return (double)INFINITY;
    }
    return t;
}

static void test_triangle_vs_moller(void) {
    uint64_t s = 3;
    int agree = 0, clear_cases = 0;
    for (int i = 0; i < 200000; ++i) {
        float v[3][3];
        double o[3], d[3];
        for (int k = 0; k < 3; ++k) {
            for (int j = 0; j < 3; ++j) {
                v[j][k] = (float)(bo_test_rand01(&s) * 2 - 1);
            }
            o[k] = (double)(float)(bo_test_rand01(&s) * 6 - 3);
            d[k] = (double)(float)(bo_test_rand01(&s) * 2 - 1 - o[k] * 0.3);
        }
        ray r = make_ray(o, d);
        double dd[3] = {(double)r.dir[0], (double)r.dir[1], (double)r.dir[2]},
               oo[3] = {(double)r.org[0], (double)r.org[1], (double)r.org[2]};
        double mu = 0.0, mv = 0.0;
        double mt = moller(oo, dd, v[0], v[1], v[2], &mu, &mv);
        ray_hit h;
        bool hit = ray_triangle_intersect(&r, v[0], v[1], v[2], &h);
        /* Only cases clear of the edges (and of t = 0) must agree. */
        double margin = fmin(fmin(fabs(mu), fabs(mv)), fabs(1.0 - mu - mv));
        if (margin < 1e-9 || (isfinite(mt) && mt < 1e-9)) {
            continue;
        }
        ++clear_cases;
        if (hit == isfinite(mt) &&
            (!hit || (fabs((double)h.t - mt) <= 1e-6 * fmax(1.0, mt) &&
                      fabs((double)h.u - mu) <= 1e-6 && fabs((double)h.v - mv) <= 1e-6))) {
            ++agree;
        }
    }
    CHECK_EQ(agree, clear_cases);
    CHECK_GT(clear_cases, 190000);

    /* Window: hits at t < tmin and t > tmax are rejected, at the bounds accepted. */
    float a[3] = {-1, -1, 5}, b[3] = {1, -1, 5}, c[3] = {0, 1, 5};
    ray r = {{0, 0, 0}, 0.0f, {0, 0, 1}, INFINITY};
    ray_hit h;
    CHECK(ray_triangle_intersect(&r, a, b, c, &h));
    CHECK_DBL_EQ(h.t, 5.0);
    r.tmin = 5.0f;
    r.tmax = 5.0f;
    CHECK(ray_triangle_intersect(&r, a, b, c, &h));
    r.tmin = nextafterf(5.0f, 6.0f);
    r.tmax = INFINITY;
    CHECK(!ray_triangle_intersect(&r, a, b, c, &h));
    CHECK_EQ(h.prim_idx, RAY_NO_HIT);
    r.tmin = 0.0f;
    r.tmax = nextafterf(5.0f, 0.0f);
    CHECK(!ray_triangle_intersect(&r, a, b, c, &h));
    /* Both faces; a degenerate triangle never. */
    ray back = {{0, 0, 10}, 0.0f, {0, 0, -1}, INFINITY};
    CHECK(ray_triangle_intersect(&back, a, b, c, &h));
    float line[3] = {0, -1, 5};
    CHECK(!ray_triangle_intersect(&r, a, b, line, &h));
    /* Bad rays never hit. */
    ray zero = {{0, 0, 0}, 0.0f, {0, 0, 0}, INFINITY};
    ray nan = {{0, 0, (float)NAN}, 0.0f, {0, 0, 1}, INFINITY};
    CHECK(!ray_triangle_intersect(&zero, a, b, c, &h));
    CHECK(!ray_triangle_intersect(&nan, a, b, c, &h));
}

/* ---- watertightness --------------------------------------------------------------- */

/* A closed UV sphere of radius rad around ctr, corners shared between triangles. */
static mesh *uv_sphere(uint32_t n_lat, uint32_t n_lon, double rad, const double ctr[3]) {
    uint32_t nv = 2 + (n_lat - 1) * n_lon, nt = 2 * n_lon * (n_lat - 1);
    float *pos = malloc(sizeof(float) * 3 * nv);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * nt);
    const double pi = 3.14159265358979323846;
    double p[3] = {0, 0, rad};
    for (int k = 0; k < 3; ++k) {
        pos[k] = (float)(ctr[k] + p[k]);
        pos[3 * (nv - 1) + (uint32_t)k] = (float)(ctr[k] - p[k]);
    }
    for (uint32_t i = 1; i < n_lat; ++i) {
        double th = pi * i / n_lat;
        for (uint32_t j = 0; j < n_lon; ++j) {
            double ph = 2 * pi * j / n_lon;
            double q[3] = {rad * sin(th) * cos(ph), rad * sin(th) * sin(ph), rad * cos(th)};
            for (int k = 0; k < 3; ++k) {
                pos[3 * (1 + (i - 1) * n_lon + j) + (uint32_t)k] = (float)(ctr[k] + q[k]);
            }
        }
    }
    uint32_t t = 0;
    for (uint32_t j = 0; j < n_lon; ++j) {
        uint32_t j1 = (j + 1) % n_lon;
        uint32_t *q = idx + 3 * t++;
        q[0] = 0, q[1] = 1 + j, q[2] = 1 + j1;
        q = idx + 3 * t++;
        q[0] = nv - 1, q[1] = 1 + (n_lat - 2) * n_lon + j1, q[2] = 1 + (n_lat - 2) * n_lon + j;
        for (uint32_t i = 1; i + 1 < n_lat; ++i) {
            uint32_t a = 1 + (i - 1) * n_lon + j, b = 1 + (i - 1) * n_lon + j1;
            uint32_t c = a + n_lon, d = b + n_lon;
            if (i + 1 < n_lat) {
                q = idx + 3 * t++;
                q[0] = a, q[1] = c, q[2] = d;
                q = idx + 3 * t++;
                q[0] = a, q[1] = d, q[2] = b;
            }
        }
    }
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, nv, idx, t, &m, NULL), (bo_error *)NULL);
    free(pos);
    free(idx);
    return m;
}

/* Rays from inside a closed mesh towards every corner and edge midpoint (where a gap
 * would be) and in random directions must all hit, on every tree. */
static void check_watertight(const mesh *m, const double in[3], int n_random, uint64_t seed) {
    uint32_t nt = mesh_n_triangles(m);
    for (int w = 0; w < N_TREES; w += 3) {
        bvh_tree *t = make_tree(m, w == 0 ? 0 : 5);
        ray_bvh *rb = flatten(t, m);
        int misses = 0, n = 0;
        uint64_t s = seed;
        for (uint32_t i = 0; i < nt; ++i) {
            float p[3][3];
            mesh_triangle(m, i, p[0], p[1], p[2]);
            for (int e = 0; e < 6; ++e) {
                double d[3];
                for (int k = 0; k < 3; ++k) {
                    double target = e < 3 ? (double)p[e][k]
                                          : 0.5 * ((double)p[e - 3][k] + (double)p[(e - 2) % 3][k]);
                    d[k] = target - in[k];
                }
                ray r = make_ray(in, d);
                ray_hit h;
                misses += !ray_bvh_intersect(rb, &r, &h, NULL);
                misses += !ray_bvh_occluded(rb, &r, NULL);
                ++n;
            }
        }
        for (int i = 0; i < n_random; ++i) {
            double d[3] = {bo_test_rand01(&s) - 0.5, bo_test_rand01(&s) - 0.5,
                           bo_test_rand01(&s) - 0.5};
            ray r = make_ray(in, d);
            ray_hit h;
            misses += !ray_bvh_intersect(rb, &r, &h, NULL);
            ++n;
        }
        CHECK_EQ(misses, 0);
        CHECK_GT(n, 1000);
        ray_bvh_destroy(rb);
        bvh_destroy(t);
    }
}

/* An axis-aligned closed room [0,g]^3: each wall a g x g grid of unit quads, corners
 * repeated per wall with the same integer coordinates. */
static mesh *room(uint32_t g) {
    uint32_t per = (g + 1) * (g + 1), nv = 6 * per, nt = 12 * g * g;
    float *pos = malloc(sizeof(float) * 3 * nv);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * nt);
    uint32_t t = 0;
    for (uint32_t w = 0; w < 6; ++w) {
        uint32_t axis = w / 2; /* the wall's normal axis */
        float level = (w & 1) ? (float)g : 0.0f;
        for (uint32_t y = 0; y <= g; ++y) {
            for (uint32_t x = 0; x <= g; ++x) {
                float *p = pos + 3 * (w * per + y * (g + 1) + x);
                p[axis] = level;
                p[(axis + 1) % 3] = (float)x;
                p[(axis + 2) % 3] = (float)y;
            }
        }
        for (uint32_t y = 0; y < g; ++y) {
            for (uint32_t x = 0; x < g; ++x) {
                uint32_t a = w * per + y * (g + 1) + x, b = a + 1, c = a + g + 1, d = c + 1;
                uint32_t *q = idx + 3 * t;
                q[0] = a, q[1] = b, q[2] = d, q[3] = a, q[4] = d, q[5] = c;
                t += 2;
            }
        }
    }
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, nv, idx, nt, &m, NULL), (bo_error *)NULL);
    free(pos);
    free(idx);
    return m;
}

/* Rays lying in the floor plane z = 0 (dz = +-0) or along the room's edge lines: the
 * slab test meets 0 * inf on every box touching the floor, and the only triangles they
 * can hit are the walls' bottom rows, at their edges. POV-Ray loses such hits; we must
 * not, and the hit must equal the brute force. */
static void test_axis_aligned_room(void) {
    const uint32_t g = 8;
    mesh *m = room(g);
    for (int w = 0; w < N_TREES; ++w) {
        bvh_tree *t = make_tree(m, w);
        ray_bvh *rb = flatten(t, m);
        uint64_t s = 90;
        int misses = 0, bad = 0, n = 0;
        for (int i = 0; i < 3000; ++i) {
            double o[3], d[3];
            o[0] = 0.5 + bo_test_rand01(&s) * (g - 1);
            o[1] = 0.5 + bo_test_rand01(&s) * (g - 1);
            o[2] = 0.0;
            d[0] = bo_test_rand01(&s) - 0.5;
            d[1] = bo_test_rand01(&s) - 0.5;
            d[2] = (i & 1) ? -0.0 : 0.0;
            if (i % 5 == 0) { /* along the corner line y = 0, z = 0 */
                o[1] = 0.0;
                d[1] = (i & 2) ? -0.0 : 0.0;
            }
            if (i % 7 == 0) { /* from the floor's integer grid lines */
                o[0] = floor(o[0]);
            }
            ray r = make_ray(o, d);
            ray_hit h, ref;
            bool hit = ray_bvh_intersect(rb, &r, &h, NULL);
            brute_closest(m, &r, &ref);
            misses += !hit;
            misses += !ray_bvh_occluded(rb, &r, NULL);
            bad += !same_hit(&h, &ref);
            ++n;
        }
        if (misses || bad) {
            fprintf(stderr, "  room/%s: %d misses, %d mismatches\n", tree_names[w], misses, bad);
        }
        CHECK_EQ(misses, 0);
        CHECK_EQ(bad, 0);
        ray_bvh_destroy(rb);
        bvh_destroy(t);
    }
    /* And the usual mix of rays. */
    check_scene("room", m, 2000, 91);
    mesh_destroy(m);
}

static void test_watertight(void) {
    double c0[3] = {0, 0, 0};
    mesh *m = uv_sphere(40, 64, 1.0, c0);
    check_watertight(m, c0, 20000, 1);
    double in[3] = {0.3, -0.2, 0.1};
    check_watertight(m, in, 5000, 2);
    mesh_destroy(m);
    double cfar[3] = {1e5, -2e5, 3e4}; /* far from the origin */
    mesh *mf = uv_sphere(30, 50, 10.0, cfar);
    check_watertight(mf, cfar, 10000, 3);
    mesh_destroy(mf);
    double ch[3] = {1e30, 0, -1e30}; /* huge */
    mesh *mh = uv_sphere(20, 30, 1e29, ch);
    check_watertight(mh, ch, 5000, 4);
    mesh_destroy(mh);
    mesh *g = soup_grid(16, 1.0, 0.0);
    /* Straight down through every grid vertex and edge midpoint: a flat sheet with
     * shared edges; an axis-parallel ray through a vertex touches up to 6 triangles. */
    bvh_tree *t = make_tree(g, 5);
    ray_bvh *rb = flatten(t, g);
    int misses = 0;
    for (int y = 0; y <= 32; ++y) {
        for (int x = 0; x <= 32; ++x) {
            ray r = {{0.5f * (float)x, 0.5f * (float)y, 3.0f}, 0.0f, {0, 0, -1}, INFINITY};
            ray_hit h;
            misses += !ray_bvh_intersect(rb, &r, &h, NULL);
        }
    }
    CHECK_EQ(misses, 0);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(g);
}

/* ---- any hit, windows ------------------------------------------------------------- */

static void test_any_hit_windows(void) {
    mesh *m = soup_random(2000, 50, 20.0, 2.0);
    bvh_tree *t = make_tree(m, 5);
    ray_bvh *rb = flatten(t, m);
    aabb b = mesh_bounds(m);
    uint64_t s = 51;
    int checked = 0, bad = 0;
    for (int i = 0; i < 3000; ++i) {
        ray r = gen_ray(m, t, &b, &s, i % 4);
        ray_hit h;
        if (!ray_bvh_intersect(rb, &r, &h, NULL)) {
            bad += ray_bvh_occluded(rb, &r, NULL);
            continue;
        }
        ++checked;
        /* [tmin, t]: blocked; [tmin, t-): clear; (t, inf]: the next hit is farther. */
        ray w = r;
        w.tmax = h.t;
        bad += !ray_bvh_occluded(rb, &w, NULL);
        ray_hit hw;
        if (h.t > 0.0f) { /* rays from a corner hit at t = 0 */
            w.tmax = nextafterf(h.t, 0.0f);
            bad += ray_bvh_occluded(rb, &w, NULL);
            bad += ray_bvh_intersect(rb, &w, &hw, NULL);
        }
        w = r;
        w.tmin = nextafterf(h.t, INFINITY);
        if (ray_bvh_intersect(rb, &w, &hw, NULL)) {
            bad += !(hw.t > h.t);
            bad += !ray_bvh_occluded(rb, &w, NULL);
            ray_hit ref;
            brute_closest(m, &w, &ref);
            bad += !same_hit(&hw, &ref);
        } else {
            bad += ray_bvh_occluded(rb, &w, NULL);
        }
    }
    CHECK_EQ(bad, 0);
    CHECK_GT(checked, 500);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* ---- batches and threads ---------------------------------------------------------- */

static void test_batch_threads(void) {
    mesh *m = soup_random(5000, 60, 20.0, 2.0);
    bvh_tree *t = make_tree(m, 3);
    ray_bvh *rb = flatten(t, m);
    aabb b = mesh_bounds(m);
    size_t n = 20011;
    ray *rays = malloc(sizeof *rays * n);
    uint64_t s = 61;
    for (size_t i = 0; i < n; ++i) {
        rays[i] = gen_ray(m, t, &b, &s, (int)(i % 4));
    }
    ray_hit *h[3];
    uint8_t *occ[3];
    ray_counters *pr[3], tot[3], otot[3];
    const uint32_t threads[3] = {1, 2, 3}, chunks[3] = {256, 7, 1000};
    bo_error err;
    bo_error_clear(&err);
    for (int k = 0; k < 3; ++k) {
        h[k] = malloc(sizeof(ray_hit) * n);
        occ[k] = malloc(n);
        pr[k] = malloc(sizeof(ray_counters) * n);
        ray_batch_config cfg = {threads[k], chunks[k]};
        tot[k] = (ray_counters){0, 0};
        otot[k] = (ray_counters){0, 0};
        CHECK_OK(ray_bvh_intersect_batch(rb, rays, n, &cfg, h[k], pr[k], &tot[k], &err), &err);
        CHECK_OK(ray_bvh_occluded_batch(rb, rays, n, &cfg, occ[k], NULL, &otot[k], &err), &err);
    }
    int hits = 0, bad = 0;
    ray_counters sum = {0, 0};
    for (size_t i = 0; i < n; ++i) {
        ray_hit one;
        ray_counters c = {0, 0};
        bool hit = ray_bvh_intersect(rb, &rays[i], &one, &c);
        hits += hit;
        bad += !same_hit(&one, &h[0][i]) || occ[0][i] != hit;
        bad += c.node_visits != pr[0][i].node_visits || c.tri_tests != pr[0][i].tri_tests;
        sum.node_visits += c.node_visits;
        sum.tri_tests += c.tri_tests;
    }
    CHECK_EQ(bad, 0);
    CHECK_GT(hits, 1000);
    CHECK_EQ(tot[0].node_visits, sum.node_visits);
    CHECK_EQ(tot[0].tri_tests, sum.tri_tests);
    CHECK_GT(sum.tri_tests, 0);
    for (int k = 1; k < 3; ++k) {
        CHECK(memcmp(h[0], h[k], sizeof(ray_hit) * n) == 0);
        CHECK(memcmp(occ[0], occ[k], n) == 0);
        CHECK(memcmp(pr[0], pr[k], sizeof(ray_counters) * n) == 0);
        CHECK_EQ(tot[k].node_visits, tot[0].node_visits);
        CHECK_EQ(otot[k].tri_tests, otot[0].tri_tests);
    }
    /* Bad configs. */
    ray_batch_config zero = {0, 256}, many = {5000, 256};
    bo_error_clear(&err);
    CHECK_EQ(ray_bvh_intersect_batch(rb, rays, n, &zero, h[0], NULL, NULL, &err),
             BO_ERR_INVALID_ARG);
    bo_error_clear(&err);
    CHECK_EQ(ray_bvh_occluded_batch(rb, rays, n, &many, occ[0], NULL, NULL, &err), BO_ERR_LIMIT);
    CHECK_OK(ray_bvh_intersect_batch(rb, rays, 0, NULL, NULL, NULL, NULL, NULL), (bo_error *)NULL);
    for (int k = 0; k < 3; ++k) {
        free(h[k]);
        free(occ[k]);
        free(pr[k]);
    }
    free(rays);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* ---- deep trees, degenerate input, bad arguments ---------------------------------- */

static void test_deep_tree(void) {
    mesh *m = soup_random(700, 70, 20.0, 2.0);
    bvh_tree *t = caterpillar(m);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    ray_bvh *rb = flatten(t, m);
    ray_bvh_info info;
    ray_bvh_get_info(rb, &info);
    /* Width 4 takes three leaves and the next inner node per flattened node, width 8
     * seven leaves and the next inner node. */
    uint32_t expect = g_width == 2 ? 699 : g_width == 4 ? 233 : 100;
    CHECK_EQ(info.depth, expect);
    CHECK_EQ(info.n_nodes, expect);
    CHECK_EQ(info.n_leaves, 700);
    aabb b = mesh_bounds(m);
    uint64_t s = 71;
    int bad = 0, hits = 0;
    size_t n = 600;
    ray *rays = malloc(sizeof *rays * n);
    ray_hit *bh = malloc(sizeof *bh * n);
    for (size_t i = 0; i < n; ++i) {
        rays[i] = gen_ray(m, t, &b, &s, (int)(i % 4));
        ray_hit h, ref;
        bool hit = ray_bvh_intersect(rb, &rays[i], &h, NULL);
        brute_closest(m, &rays[i], &ref);
        hits += hit;
        bad += !same_hit(&h, &ref) || ray_bvh_occluded(rb, &rays[i], NULL) != hit;
    }
    ray_batch_config cfg = {2, 16};
    CHECK_OK(ray_bvh_intersect_batch(rb, rays, n, &cfg, bh, NULL, NULL, &err), &err);
    for (size_t i = 0; i < n; ++i) {
        ray_hit ref;
        brute_closest(m, &rays[i], &ref);
        bad += !same_hit(&bh[i], &ref);
    }
    CHECK_EQ(bad, 0);
    CHECK_GT(hits, 30);
    free(rays);
    free(bh);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* The flattened node count, from a count of its own: width 2 keeps every inner node of
 * the source tree; width 4 folds into each node up to three more children, so a
 * node stands for one to three source inner nodes. The node array is allocated at
 * exactly that count (ray_bvh_create counts first), which ASan holds it to. */
static void test_node_counts(void) {
    mesh *m = soup_random(900, 90, 20.0, 2.0);
    for (int w = 0; w < N_TREES; ++w) {
        bvh_tree *t = make_tree(m, w);
        bvh_stats st;
        bvh_stats_compute(t, &st);
        uint32_t inner = st.n_nodes - st.n_leaves;
        ray_bvh *rb = flatten(t, m);
        ray_bvh_info info;
        ray_bvh_get_info(rb, &info);
        if (g_width == 2) {
            CHECK_EQ(info.n_nodes, inner);
        } else {
            CHECK_GE(info.n_nodes, (inner + g_width - 2) / (g_width - 1));
            CHECK_LE(info.n_nodes, inner);
        }
        CHECK_EQ(info.n_leaves, st.n_leaves);
        ray_bvh_destroy(rb);
        bvh_destroy(t);
    }
    mesh_destroy(m);
}

/* A tree whose links loop (not a tree: bvh_validate refuses it) is refused by
 * ray_bvh_create too, within its allocations (ASan holds it to them), instead of being
 * flattened until memory runs out. */
static void test_cyclic_tree(void) {
    mesh *m = soup_random(64, 91, 20.0, 2.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    /* The root's second child, an inner node, gets the root as its own second child. */
    uint32_t c = t->nodes[t->root].child[1];
    CHECK(!bvh__is_leaf(&t->nodes[c]));
    t->nodes[c].child[1] = t->root;
    t->nodes[t->root].box = aabb_union(t->nodes[t->root].box, t->nodes[c].box);
    bo_error err;
    bo_error_clear(&err);
    ray_bvh *rb = NULL;
    ray_bvh_config cfg;
    ray_bvh_config_defaults(&cfg);
    cfg.width = g_width;
    CHECK_EQ(ray_bvh_create(t, m, &cfg, &rb, &err), BO_ERR_INVALID_ARG);
    CHECK(rb == NULL);
    /* Either bound trips first: the leaves' slots or the inner nodes'. */
    CHECK_CONTAINS(err.message, "ray_bvh_create: the tree");
    CHECK_CONTAINS(err.message, "than");
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_degenerate_and_args(void) {
    /* All copies of one triangle: ties everywhere, the lowest id must win. */
    mesh *same = soup_identical(50);
    for (int w = 0; w < N_TREES; ++w) {
        bvh_tree *t = make_tree(same, w);
        ray_bvh *rb = flatten(t, same);
        ray r = {{0.2f, 0.2f, 1.0f}, 0.0f, {0, 0, -1}, INFINITY};
        ray_hit h;
        CHECK(ray_bvh_intersect(rb, &r, &h, NULL));
        CHECK_EQ(h.prim_idx, 0);
        CHECK_DBL_EQ(h.t, 1.0);
        ray_bvh_destroy(rb);
        bvh_destroy(t);
    }
    mesh_destroy(same);
    /* Zero-area triangles only: stored none, never hit. */
    float pos[9] = {0, 0, 0, 1, 1, 1, 2, 2, 2};
    uint32_t idx[6] = {0, 1, 2, 1, 1, 2};
    mesh *deg = NULL;
    CHECK_OK(mesh_create(pos, 3, idx, 2, &deg, NULL), (bo_error *)NULL);
    bvh_tree *t = make_tree(deg, 0);
    ray_bvh *rb = flatten(t, deg);
    ray_bvh_info info;
    ray_bvh_get_info(rb, &info);
    CHECK_EQ(info.n_tris, 0);
    ray r = {{1, 1, 5}, 0.0f, {0, 0, -1}, INFINITY};
    ray_hit h;
    CHECK(!ray_bvh_intersect(rb, &r, &h, NULL));
    CHECK(!ray_bvh_occluded(rb, &r, NULL));
    CHECK_EQ(h.prim_idx, RAY_NO_HIT);
    CHECK(isinf(h.t));
    ray_bvh_destroy(rb);
    /* A tree over another mesh, and NULLs, are refused. */
    mesh *other = soup_random(2, 80, 5.0, 1.0);
    bo_error err;
    bo_error_clear(&err);
    ray_bvh *bad = NULL;
    CHECK_EQ(ray_bvh_create(t, other, NULL, &bad, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "outside the box");
    CHECK(bad == NULL);
    mesh *three = soup_random(3, 81, 5.0, 1.0);
    bo_error_clear(&err);
    CHECK_EQ(ray_bvh_create(t, three, NULL, &bad, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "2 primitives but the mesh 3");
    CHECK_EQ(ray_bvh_create(NULL, three, NULL, &bad, NULL), BO_ERR_INVALID_ARG);
    ray_bvh_config wide = {16, RAY_ISA_AUTO, 1};
    bo_error_clear(&err);
    CHECK_EQ(ray_bvh_create(t, deg, &wide, &bad, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "width 16");
    ray_bvh_destroy(NULL);
    bvh_destroy(t);
    mesh_destroy(other);
    mesh_destroy(three);
    mesh_destroy(deg);
    /* A single triangle: the root is a leaf. */
    mesh *one = soup_random(1, 82, 1.0, 1.0);
    t = make_tree(one, 0);
    rb = flatten(t, one);
    float a[3], b[3], c[3];
    mesh_triangle(one, 0, a, b, c);
    ray q = {
        {(a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3, 10.0f}, 0.0f, {0, 0, -1}, INFINITY};
    CHECK(ray_bvh_intersect(rb, &q, &h, NULL));
    CHECK_EQ(h.prim_idx, 0);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(one);
}


/* (float)v, through memory: GCC 12 at -O2 was seen to keep the double in a loop that
 * stored (float)v and read it back as double. */
static float round_to_float(double v) {
    volatile float f = (float)v;
    return f;
}

/* A test for ray_bvh_intersect_with: the watertight test on one triangle, by id. */
typedef struct precise_ctx {
    const mesh *m;
    const ray_precise *r;
    uint64_t calls;
} precise_ctx;

static bool precise_test(void *ctx, uint32_t prim, float tmin, float tmax, float *t) {
    precise_ctx *c = ctx;
    c->calls++;
    float a[3], b[3], d[3];
    mesh_triangle(c->m, prim, a, b, d);
    ray_hit h;
    if (!ray_triangle_intersect_precise(c->r, a, b, d, &h)) {
        return false;
    }
    *t = h.t;
    return h.t >= tmin && h.t <= tmax;
}

/* ray_precise: origins that float cannot hold (a hit point far from the origin) give
 * the hits of a brute-force loop of the exact test from that origin, through every tree
 * and width; a float origin gives exactly the plain query's hit; a custom test through
 * ray_bvh_intersect_with, with slack, finds the same hits. */
static void test_precise_origins(void) {
    const uint32_t run_width = g_width;
    for (int far = 0; far < 2; ++far) {
        double off = far ? 60000.0 : 0.0;
        mesh *m0 = soup_random(1500, 33 + (uint64_t)far, 20.0, 2.0);
        /* The soup moved by off on x (exact: its coordinates are multiples of the float
         * step there, as floats at 6e4 are). */
        uint32_t nv = mesh_n_vertices(m0), nt = mesh_n_triangles(m0);
        float *pos = malloc(sizeof *pos * 3 * nv);
        memcpy(pos, mesh_positions(m0), sizeof *pos * 3 * nv);
        for (uint32_t i = 0; i < nv; ++i) {
            pos[3 * i] = (float)((double)pos[3 * i] + off);
        }
        mesh *m = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(mesh_create(pos, nv, mesh_indices(m0), nt, &m, &err), &err);
        uint64_t s = 99 + (uint64_t)far;
        for (int which = 0; which < N_TREES; ++which) {
            for (uint32_t width = 2; width <= 8; width *= 2) {
                g_width = width;
                bvh_tree *t = make_tree(m, which);
                ray_bvh *rb = flatten(t, m);
                size_t bad = 0, hits = 0;
                for (int k = 0; k < 400; ++k) {
                    ray_precise r;
                    for (int a = 0; a < 3; ++a) {
                        /* Not a float: a point between float steps. */
                        r.org[a] = (bo_test_rand01(&s) - 0.5) * 30.0 + (a == 0 ? off : 0.0) +
                                   1e-9 * bo_test_rand01(&s);
                        r.dir[a] = (float)(bo_test_rand01(&s) - 0.5);
                    }
                    r.tmin = 0.0f;
                    r.tmax = INFINITY;
                    ray_hit got, want = {INFINITY, 0, 0, RAY_NO_HIT};
                    bool h = ray_bvh_intersect_precise(rb, &r, &got, NULL);
                    for (uint32_t p = 0; p < nt; ++p) {
                        float a[3], b[3], c[3];
                        mesh_triangle(m, p, a, b, c);
                        ray_hit one;
                        if (ray_triangle_intersect_precise(&r, a, b, c, &one) &&
                            (one.t < want.t || (one.t == want.t && p < want.prim_idx))) {
                            want = one;
                            want.prim_idx = p;
                        }
                    }
                    hits += h;
                    bad += h != (want.prim_idx != RAY_NO_HIT) ||
                           (h && (got.prim_idx != want.prim_idx || got.t != want.t));
                    precise_ctx c = {m, &r, 0};
                    ray_hit cb;
                    bool hc = ray_bvh_intersect_with(rb, &r, precise_test, &c, 0.01f, &cb, NULL);
                    bad += hc != h || (h && (cb.prim_idx != got.prim_idx || cb.t != got.t));
                    /* The same ray from the float nearest its origin: the plain query. */
                    ray plain;
                    ray_precise q = r;
                    for (int a = 0; a < 3; ++a) {
                        plain.org[a] = round_to_float(r.org[a]);
                        q.org[a] = (double)plain.org[a];
                        plain.dir[a] = r.dir[a];
                    }
                    plain.tmin = r.tmin;
                    plain.tmax = r.tmax;
                    ray_hit hp, hq;
                    bool bp = ray_bvh_intersect(rb, &plain, &hp, NULL);
                    bool bq = ray_bvh_intersect_precise(rb, &q, &hq, NULL);
                    size_t b3 = bp != bq || (bp && (hp.prim_idx != hq.prim_idx || hp.t != hq.t ||
                                               hp.u != hq.u || hp.v != hq.v));
                    bad += b3;
                }
                if (bad != 0) {
                    fprintf(stderr, "%s, width %u, offset %g: %zu of 400 rays wrong\n",
                            tree_names[which], width, off, bad);
                }
                CHECK_EQ(bad, 0u);
                CHECK_GT(hits, 20u);
                ray_bvh_destroy(rb);
                bvh_destroy(t);
            }
        }
        g_width = run_width;
        mesh_destroy(m);
        mesh_destroy(m0);
        free(pos);
    }
}

/* ray_bvh_create copies the corners on several threads for a large tree: the flattened
 * copy (nodes, slots, corners, ids) is the same byte for byte as on one thread. */
static void test_threaded_flatten(void) {
    mesh *m = soup_random(70000, 58, 50.0, 1.0);
    bvh_tree *t = make_tree(m, 0);
    ray_bvh_config cfg;
    ray_bvh_config_defaults(&cfg);
    cfg.width = g_width;
    cfg.isa = g_isa;
    ray_bvh *one = NULL, *three = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(ray_bvh_create(t, m, &cfg, &one, &err), &err);
    cfg.n_threads = 3;
    CHECK_OK(ray_bvh_create(t, m, &cfg, &three, &err), &err);
    CHECK_EQ(one->n_tris, 70000u);
    CHECK_EQ(three->n_tris, one->n_tris);
    CHECK_EQ(three->n_nodes, one->n_nodes);
    CHECK(memcmp(one->tris, three->tris, sizeof(ray__tri) * one->n_tris) == 0);
    size_t node_bytes = g_width == 8   ? sizeof(ray__node8)
                        : g_width == 4 ? sizeof(ray__node4)
                                       : sizeof(ray__node);
    const void *n1 = g_width == 8 ? (const void *)one->nodes8
                     : g_width == 4 ? (const void *)one->nodes4 : (const void *)one->nodes;
    const void *n3 = g_width == 8 ? (const void *)three->nodes8
                     : g_width == 4 ? (const void *)three->nodes4 : (const void *)three->nodes;
    CHECK(memcmp(n1, n3, node_bytes * one->n_nodes) == 0);
    ray_bvh_destroy(one);
    ray_bvh_destroy(three);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Keyed queries (ray_bvh_set_keys, ray_bvh_intersect_query): the closest hit among the
 * triangles whose key is in the range equals a brute-force loop over those triangles
 * alone, for every tree, for single keys, ranges, a range no triangle has and keys set
 * again; a key range that is not contiguous in space (keys by triangle id modulo 7)
 * still gives exact results; with no keys set, a keyed query hits nothing. */
static void test_keyed_queries(void) {
    mesh *m = soup_random(1200, 57, 20.0, 2.0);
    uint32_t nt = mesh_n_triangles(m);
    uint32_t *key = malloc(sizeof *key * nt);
    aabb b = mesh_bounds(m);
    for (int which = 0; which < N_TREES; which += 2) {
        bvh_tree *t = make_tree(m, which);
        ray_bvh *rb = flatten(t, m);
        ray_query q;
        ray_query_defaults(&q);
        q.keyed = true;
        ray_precise rp0 = {{0.0, 0.0, 0.0}, {1.0f, 0.0f, 0.0f}, 0.0f, INFINITY};
        ray_hit h0;
        CHECK(!ray_bvh_intersect_query(rb, &rp0, &q, &h0, NULL)); /* no keys yet */
        for (int scheme = 0; scheme < 2; ++scheme) {
            /* 0: keys by position (x of the first corner, 6 bands); 1: id modulo 7. */
            for (uint32_t i = 0; i < nt; ++i) {
                float a[3], c1[3], c2[3];
                mesh_triangle(m, i, a, c1, c2);
                double f = ((double)a[0] - (double)b.min[0]) /
                           ((double)b.max[0] - (double)b.min[0] + 1e-9);
                key[i] = scheme == 0 ? (uint32_t)(6.0 * f) : i % 7;
            }
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(ray_bvh_set_keys(rb, key, &err), &err);
            static const uint32_t ranges[][2] = {{0, 0}, {2, 3}, {5, 6}, {0, 6}, {9, 12}};
            uint64_t s = 400 + (uint64_t)which;
            int hits = 0, bad = 0;
            for (int k = 0; k < 300; ++k) {
                ray r = gen_ray(m, t, &b, &s, k % 4);
                ray_precise rp = {{(double)r.org[0], (double)r.org[1], (double)r.org[2]},
                                  {r.dir[0], r.dir[1], r.dir[2]},
                                  r.tmin,
                                  r.tmax};
                for (size_t g = 0; g < sizeof ranges / sizeof ranges[0]; ++g) {
                    q.key_lo = ranges[g][0];
                    q.key_hi = ranges[g][1];
                    ray_hit h, ref = {INFINITY, 0.0f, 0.0f, RAY_NO_HIT};
                    bool hit = ray_bvh_intersect_query(rb, &rp, &q, &h, NULL);
                    for (uint32_t i = 0; i < nt; ++i) {
                        if (key[i] < q.key_lo || key[i] > q.key_hi) {
                            continue;
                        }
                        float a[3], c1[3], c2[3];
                        mesh_triangle(m, i, a, c1, c2);
                        ray_hit x;
                        if (ray_triangle_intersect(&r, a, c1, c2, &x) && x.t < ref.t) {
                            ref = x;
                            ref.prim_idx = i;
                        }
                    }
                    hits += hit;
                    bad += hit != (ref.prim_idx != RAY_NO_HIT) || (hit && !same_hit(&h, &ref));
                }
            }
            CHECK_EQ(bad, 0);
            CHECK_GT(hits, 100);
        }
        ray_bvh_destroy(rb);
        bvh_destroy(t);
    }
    free(key);
    mesh_destroy(m);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_random_soups),    BO_TEST(test_grids_and_flat),
        BO_TEST(test_precise_origins),
        BO_TEST(test_extreme_scales),  BO_TEST(test_triangle_vs_moller),
        BO_TEST(test_watertight),      BO_TEST(test_axis_aligned_room),
        BO_TEST(test_any_hit_windows), BO_TEST(test_batch_threads),
        BO_TEST(test_deep_tree),       BO_TEST(test_degenerate_and_args),
        BO_TEST(test_node_counts),     BO_TEST(test_cyclic_tree),
        BO_TEST(test_keyed_queries),   BO_TEST(test_threaded_flatten),
    };
    /* Width 8 with each instruction set (capped to what the CPU has), then 4 and 2. */
    static const struct {
        uint32_t width;
        ray_isa isa;
        const char *name;
    } runs[] = {
        {8, RAY_ISA_AVX512, "8, AVX-512"}, {8, RAY_ISA_AVX2, "8, AVX2"},
        {8, RAY_ISA_SSE2, "8, SSE2"},     {4, RAY_ISA_AUTO, "4"},
        {2, RAY_ISA_AUTO, "2"},
    };
    int rc = 0;
    for (size_t i = 0; i < sizeof runs / sizeof runs[0]; ++i) {
        g_width = runs[i].width;
        g_isa = runs[i].isa;
        fprintf(stderr, "-- node width %s\n", runs[i].name);
        rc |= bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    }
    return rc;
}
