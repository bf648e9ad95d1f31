/* The insertion optimizer: invariants after every batch, each stop rule, determinism,
 * exactness of the reinsertion search, degenerate scenes, and ray queries. */
#include "check.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "core/optimize.h"
#include "optimize_internal.h"
#include "soup.h"
#include "test_tree.h"

static bvh_optimize_config test_config(void) {
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    c.validate_each_batch = true;
    return c;
}

static void test_validates_every_batch_all_measures(void) {
    for (int sel = 0; sel < 3; ++sel) {
        for (int b = 0; b < 3; ++b) {
            mesh *m = soup_random(3000, 100 + (uint64_t)(sel * 3 + b), 50.0, 3.0);
            bvh_tree *t = test_build_tree(m, (bvh_builder)b);
            double before = bvh_cost_sah(t, NULL);
            bvh_optimize_config c = test_config();
            c.select = (bvh_select_measure)sel;
            c.max_batches = 40;
            bvh_optimize_result r;
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(bvh_optimize(t, &c, &r, NULL, &err), &err);
            CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
            double after = bvh_cost_sah(t, NULL);
            CHECK_DBL_EQ(r.cost_after, after);
            CHECK_NEAR(r.cost_before, before, 1e-12);
            CHECK_DBL_LE(after, before);
            CHECK_GT(r.moves_kept, 0);
            /* A median tree of a random soup has something to gain (about 3.5% in 40
             * batches here). */
            if (b == BVH_BUILDER_MEDIAN) {
                CHECK_DBL_LT(after, 0.99 * before);
            }
            bvh_destroy(t);
            mesh_destroy(m);
        }
    }
}

static void test_stop_batch_limit(void) {
    mesh *m = soup_random(2000, 1, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    bvh_optimize_config c = test_config();
    c.max_batches = 7;
    c.converge_batches = 0;
    bvh_optimize_result r;
    bvh_trace *tr = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_BATCH_LIMIT);
    CHECK_EQ(r.batches, 7);
    CHECK_EQ(bvh_trace_count(tr), 8); /* batch 0 plus one point per batch */
    const bvh_trace_point *p = bvh_trace_points(tr);
    for (uint32_t i = 1; i < bvh_trace_count(tr); ++i) {
        CHECK_EQ(p[i].batch, i);
        CHECK_DBL_LE(p[i].cost, p[i - 1].cost); /* worsening moves are undone */
        CHECK_DBL_EQ(p[i].best_cost, p[i].cost);
        CHECK_DBL_GE(p[i].seconds, p[i - 1].seconds);
    }
    CHECK_NEAR(p[bvh_trace_count(tr) - 1].cost, r.cost_after, 1e-9);
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_stop_target_cost(void) {
    mesh *m = soup_random(2000, 2, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    double before = bvh_cost_sah(t, NULL);
    bvh_optimize_config c = test_config();
    c.target_cost = 0.97 * before;
    bvh_optimize_result r;
    bvh_trace *tr = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_TARGET_COST);
    CHECK_DBL_LE(r.cost_after, c.target_cost * (1 + 1e-9));
    /* It stopped as soon as the target was met: the point before was above it. */
    uint32_t n = bvh_trace_count(tr);
    CHECK_GE(n, 2);
    CHECK_DBL_GT(bvh_trace_points(tr)[n - 2].cost, c.target_cost);
    /* A target already met means no batch at all. */
    bvh_optimize_config c2 = test_config();
    c2.target_cost = 2.0 * before;
    CHECK_OK(bvh_optimize(t, &c2, &r, NULL, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_TARGET_COST);
    CHECK_EQ(r.batches, 0);
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* A clock that advances a fixed step on every reading. */
static double step_clock(void *user) {
    double *t = user;
    *t += 0.001;
    return *t;
}

static void test_stop_time_limit(void) {
    mesh *m = soup_random(5000, 3, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    bvh_optimize_config c = test_config();
    c.validate_each_batch = false;
    c.converge_batches = 0;
    double now = 0.0;
    c.clock = step_clock;
    c.clock_user = &now;
    c.time_limit = 0.05;
    bvh_optimize_result r;
    bvh_trace *tr = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_TIME_LIMIT);
    /* Checked before every batch and every 64 moves: at most a few readings late. */
    CHECK_DBL_LE(r.seconds, c.time_limit + 0.005);
    CHECK_DBL_GE(r.seconds, c.time_limit);
    CHECK_GT(r.batches, 0);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_stop_converged_and_switch(void) {
    mesh *m = soup_random(1500, 4, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    bvh_optimize_config c = test_config();
    c.random_after = 0;
    c.converge_batches = 3;
    c.select = BVH_SELECT_AREA;
    bvh_optimize_result r;
    bvh_trace *tr = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_CONVERGED);
    CHECK(!r.switched_to_random);
    const bvh_trace_point *p = bvh_trace_points(tr);
    uint32_t n = bvh_trace_count(tr);
    CHECK_GE(n, 4);
    /* The last three batches brought no relative gain above converge_rel. */
    CHECK_DBL_GE(p[n - 1].cost, p[n - 4].cost * (1.0 - c.converge_rel));
    bvh_trace_destroy(tr);

    /* With random_after, the switch comes first and convergence is judged afresh. */
    bvh_optimize_config c2 = test_config();
    c2.select = BVH_SELECT_AREA;
    c2.random_after = 2;
    c2.converge_batches = 3;
    CHECK_OK(bvh_optimize(t, &c2, &r, NULL, &err), &err);
    CHECK(r.switched_to_random);
    CHECK_EQ(r.stop_reason, BVH_STOP_CONVERGED);
    CHECK_GE(r.batches, r.switch_batch + 3);
    bvh_destroy(t);
    mesh_destroy(m);
}

typedef struct cancel_state {
    uint32_t calls, stop_at;
    double last_cost;
} cancel_state;

static bool cancel_cb(void *user, uint32_t batch, double seconds, double cost) {
    cancel_state *s = user;
    ++s->calls;
    s->last_cost = cost;
    (void)seconds;
    return batch < s->stop_at;
}

static void test_cancel_by_callback(void) {
    mesh *m = soup_random(2000, 5, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    bvh_optimize_config c = test_config();
    cancel_state cs = {0, 4, 0.0};
    c.progress = cancel_cb;
    c.progress_user = &cs;
    bvh_optimize_result r;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_optimize(t, &c, &r, NULL, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_CANCELLED);
    CHECK_EQ(r.batches, 4);
    CHECK_EQ(cs.calls, 4);
    CHECK_NEAR(cs.last_cost, r.cost_after, 1e-9);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_seeded_runs_identical(void) {
    mesh *m = soup_random(2500, 6, 50.0, 3.0);
    for (int sel = 0; sel < 3; ++sel) {
        bvh_tree *a = test_build_tree(m, BVH_BUILDER_MEDIAN),
                 *b = test_build_tree(m, BVH_BUILDER_MEDIAN);
        bvh_optimize_config c = test_config();
        c.select = (bvh_select_measure)sel;
        c.max_batches = 30;
        c.seed = 42;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_optimize(a, &c, NULL, NULL, &err), &err);
        CHECK_OK(bvh_optimize(b, &c, NULL, NULL, &err), &err);
        CHECK_EQ(bvh_n_nodes(a), bvh_n_nodes(b));
        CHECK_EQ(bvh_root(a), bvh_root(b));
        int same = 1;
        for (uint32_t i = 0; i < bvh_n_nodes(a); ++i) {
            aabb x = bvh_node_box(a, i), y = bvh_node_box(b, i);
            same &= aabb_equal(&x, &y) && bvh_node_parent(a, i) == bvh_node_parent(b, i);
        }
        CHECK(same);
        bvh_destroy(a);
        bvh_destroy(b);
    }
    /* A different seed gives a different random run. */
    bvh_tree *a = test_build_tree(m, BVH_BUILDER_MEDIAN),
             *b = test_build_tree(m, BVH_BUILDER_MEDIAN);
    bvh_optimize_config c = test_config();
    c.select = BVH_SELECT_RANDOM;
    c.max_batches = 10;
    c.seed = 1;
    CHECK_OK(bvh_optimize(a, &c, NULL, NULL, NULL), (bo_error *)NULL);
    c.seed = 2;
    CHECK_OK(bvh_optimize(b, &c, NULL, NULL, NULL), (bo_error *)NULL);
    CHECK(bvh_cost_sah(a, NULL) != bvh_cost_sah(b, NULL));
    bvh_destroy(a);
    bvh_destroy(b);
    mesh_destroy(m);
}

/* The growth of the summed inner area when x joins node y, by walking y's ancestors. */
static double insertion_cost_exhaustive(const bvh_tree *t, uint32_t y, const aabb *x) {
    aabb yb = bvh_node_box(t, y);
    double c = aabb_union_area(&yb, x);
    for (uint32_t a = bvh_node_parent(t, y); a != BVH_NONE; a = bvh_node_parent(t, a)) {
        aabb ab = bvh_node_box(t, a);
        c += aabb_union_area(&ab, x) - aabb_area(&ab);
    }
    return c;
}

static void test_search_matches_exhaustive(void) {
    uint64_t s = 77;
    for (int trial = 0; trial < 200; ++trial) {
        uint32_t n = 2 + (uint32_t)(bo_test_rand01(&s) * 60);
        mesh *m = soup_random(n, 500 + (uint64_t)trial, 10.0, 2.0);
        bvh_tree *t = test_build_tree(m, (bvh_builder)(trial % 3));
        bvh__search_heap heap;
        heap.items = malloc(sizeof(bvh__heap_entry) * bvh_n_nodes(t));
        heap.cap = bvh_n_nodes(t);
        for (int q = 0; q < 10; ++q) {
            aabb x;
            for (int k = 0; k < 3; ++k) {
                float a = (float)(bo_test_rand01(&s) * 12 - 1);
                float w = (float)(bo_test_rand01(&s) * (q < 5 ? 1.0 : 8.0));
                x.min[k] = a;
                x.max[k] = a + w;
            }
            double got;
            uint32_t y = bvh__find_insertion(t, &x, &heap, &got);
            double best = (double)INFINITY;
            for (uint32_t i = 0; i < bvh_n_nodes(t); ++i) {
                double c = insertion_cost_exhaustive(t, i, &x);
                best = c < best ? c : best;
            }
            CHECK_NEAR(got, best, 1e-12);
            CHECK_NEAR(insertion_cost_exhaustive(t, y, &x), best, 1e-12);
        }
        free(heap.items);
        bvh_destroy(t);
        mesh_destroy(m);
    }
}

static void test_measure_combined(void) {
    /* Root over A=[0,1]^3 and B=[2,3]x[0,1]^2 ... use three cubes; inner node AB. */
    const aabb boxes[4] = {{{0, 0, 0}, {1, 1, 1}},
                           {{1.5f, 0, 0}, {2.5f, 1, 1}},
                           {{10, 0, 0}, {11, 1, 1}},
                           {{10, 0, 0}, {10, 0, 0}}};
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_build(boxes, 3, NULL, &t, &err), &err);
    /* The inner node over A, B: SA = 12, children 6 and 6:
     * M_sum = 12 / 6 = 2, M_min = 12 / 6 = 2, M_area = 12 -> 48. */
    uint32_t ab = BVH_NONE;
    for (uint32_t i = 0; i < bvh_n_nodes(t); ++i) {
        if (!bvh_node_is_leaf(t, i) && i != bvh_root(t)) {
            ab = i;
        }
    }
    CHECK(ab != BVH_NONE);
    CHECK_DBL_EQ(bvh__measure_combined(t, ab), 48.0);
    bvh_destroy(t);
    /* A node over C and a point inside C's box: the zero-area child is floored at
     * 1e-3 * SA(N): M_min = 1000, M_sum = 6 / 3 = 2, so 2 * 1000 * 6. */
    CHECK_OK(bvh_build(boxes + 2, 2, NULL, &t, &err), &err);
    double mc = bvh__measure_combined(t, bvh_root(t));
    CHECK_NEAR(mc, 12000.0, 1e-12);
    CHECK(isfinite(mc));
    bvh_destroy(t);
}

static void optimize_and_check(const char *what, mesh *m) {
    for (int b = 0; b < 3; ++b) {
        bvh_tree *t = test_build_tree(m, (bvh_builder)b);
        if (!t) {
            continue;
        }
        double before = bvh_cost_sah(t, NULL);
        bvh_optimize_config c = test_config();
        c.max_batches = 60;
        bvh_optimize_result r;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_optimize(t, &c, &r, NULL, &err), &err);
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        double after = bvh_cost_sah(t, NULL);
        CHECK(isfinite(after));
        if (!(after <= before * (1 + 1e-12))) {
            fprintf(stderr, "%s/%s: %.17g > %.17g\n", what, bvh_builder_name((bvh_builder)b),
                    after, before);
            CHECK_DBL_LE(after, before * (1 + 1e-12));
        }
        CHECK_OK(bvh_collapse(t, NULL, &err), &err);
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        bvh_destroy(t);
    }
    mesh_destroy(m);
}

static void test_degenerate_scenes(void) {
    optimize_and_check("identical", soup_identical(2000));
    optimize_and_check("flat grid", soup_grid(30, 0.5, 0.0));
    optimize_and_check("1e30", soup_scaled(2000, 9, 1e30));
    optimize_and_check("1e-30", soup_scaled(2000, 10, 1e-30));
    optimize_and_check("one centroid", soup_one_centroid(3000, 11));
    optimize_and_check("stadium", soup_stadium(3000, 12));
    optimize_and_check("tiny", soup_random(3, 13, 1.0, 0.5));
    optimize_and_check("four", soup_random(4, 14, 1.0, 0.5));
    /* Zero-area root: every triangle is the same point. */
    float pos[3] = {1, 1, 1};
    uint32_t idx[30] = {0};
    mesh *pt = NULL;
    CHECK_OK(mesh_create(pos, 1, idx, 10, &pt, NULL), (bo_error *)NULL);
    bvh_tree *t = test_build_tree(pt, BVH_BUILDER_SWEEP);
    bvh_optimize_result r;
    CHECK_OK(bvh_optimize(t, NULL, &r, NULL, NULL), (bo_error *)NULL);
    CHECK_EQ(r.stop_reason, BVH_STOP_NOTHING_TO_DO);
    bvh_destroy(t);
    mesh_destroy(pt);
}

static void test_rejects_collapsed_tree(void) {
    mesh *m = soup_random(500, 15, 10.0, 1.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_collapse(t, NULL, &err), &err);
    CHECK_EQ(bvh_optimize(t, NULL, NULL, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "one primitive per leaf");
    bo_error_clear(&err);
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    c.batch_fraction = 0.0;
    bvh_tree *t2 = test_build_tree(m, BVH_BUILDER_SWEEP);
    CHECK_EQ(bvh_optimize(t2, &c, NULL, NULL, &err), BO_ERR_INVALID_ARG);
    bvh_destroy(t2);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Closest hit by Moller-Trumbore in double; returns t or INFINITY. */
static double ray_tri(const double o[3], const double d[3], const float *a, const float *b,
                      const float *c) {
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
    double inv = 1.0 / det;
    double u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) * inv;
    if (u < 0.0 || u > 1.0) {
        return (double)INFINITY;
    }
    q[0] = s[1] * e1[2] - s[2] * e1[1];
    q[1] = s[2] * e1[0] - s[0] * e1[2];
    q[2] = s[0] * e1[1] - s[1] * e1[0];
    double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * inv;
    if (v < 0.0 || u + v > 1.0) {
        return (double)INFINITY;
    }
    double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
    return t > 0.0 ? t : HUGE_VAL;
}

/* Slab test in double; robust to zero direction components through IEEE infinities
 * (0 * inf cannot occur: a zero component only meets finite box distances). */
static bool ray_box(const double o[3], const double inv_d[3], const aabb *b, double tmax) {
    double t0 = 0.0, t1 = tmax;
    for (int k = 0; k < 3; ++k) {
        double lo = ((double)b->min[k] - o[k]) * inv_d[k];
        double hi = ((double)b->max[k] - o[k]) * inv_d[k];
        if (isnan(lo) || isnan(hi)) {
            /* Origin exactly on the slab plane with a parallel ray: inside. */
            if (o[k] < (double)b->min[k] || o[k] > (double)b->max[k]) {
                return false;
            }
            continue;
        }
        if (lo > hi) {
            double t = lo;
            lo = hi;
            hi = t;
        }
        t0 = lo > t0 ? lo : t0;
        t1 = hi < t1 ? hi : t1;
        if (t0 > t1) {
            return false;
        }
    }
    return true;
}

static void closest_hit_tree(const bvh_tree *t, const mesh *m, const double o[3],
                             const double d[3], double *best_t, uint32_t *best_tri) {
    double inv_d[3] = {1.0 / d[0], 1.0 / d[1], 1.0 / d[2]};
    uint32_t stack[4096];
    size_t sp = 0;
    stack[sp++] = bvh_root(t);
    *best_t = (double)INFINITY;
    *best_tri = UINT32_MAX;
    while (sp) {
        uint32_t id = stack[--sp];
        aabb b = bvh_node_box(t, id);
        if (!ray_box(o, inv_d, &b, *best_t)) {
            continue;
        }
        if (bvh_node_is_leaf(t, id)) {
            const uint32_t *prims;
            uint32_t np;
            bvh_node_prims(t, id, &prims, &np);
            for (uint32_t i = 0; i < np; ++i) {
                float a[3], bb[3], c[3];
                mesh_triangle(m, prims[i], a, bb, c);
                double h = ray_tri(o, d, a, bb, c);
                if (isfinite(h) && (h < *best_t || (h == *best_t && prims[i] < *best_tri))) {
                    *best_t = h;
                    *best_tri = prims[i];
                }
            }
        } else if (sp + 2 <= sizeof stack / sizeof stack[0]) {
            stack[sp++] = bvh_node_child(t, id, 0);
            stack[sp++] = bvh_node_child(t, id, 1);
        }
    }
}

static void test_rays_match_brute_force(void) {
    mesh *m = soup_random(4000, 16, 20.0, 2.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    bvh_optimize_config c = test_config();
    c.max_batches = 80;
    CHECK_OK(bvh_optimize(t, &c, NULL, NULL, NULL), (bo_error *)NULL);
    bvh_tree *tc = NULL;
    CHECK_OK(bvh_clone(t, &tc, NULL), (bo_error *)NULL);
    CHECK_OK(bvh_collapse(tc, NULL, NULL), (bo_error *)NULL);
    uint64_t s = 99;
    int mismatches = 0, hits = 0;
    for (int r = 0; r < 3000; ++r) {
        double o[3], d[3], len = 0.0;
        for (int k = 0; k < 3; ++k) {
            o[k] = bo_test_rand01(&s) * 30 - 5;
            d[k] = bo_test_rand01(&s) * 2 - 1;
        }
        if (r % 10 == 0) {
            d[0] = d[1] = 0.0; /* axis-parallel rays too */
            d[2] = 1.0;
        }
        for (int k = 0; k < 3; ++k) {
            len += d[k] * d[k];
        }
        len = sqrt(len);
        for (int k = 0; k < 3; ++k) {
            d[k] /= len;
        }
        double bt = (double)INFINITY;
        uint32_t btri = UINT32_MAX;
        for (uint32_t i = 0; i < mesh_n_triangles(m); ++i) {
            float a[3], b[3], cc[3];
            mesh_triangle(m, i, a, b, cc);
            double h = ray_tri(o, d, a, b, cc);
            if (h < bt) {
                bt = h;
                btri = i;
            }
        }
        const bvh_tree *trees[2] = {t, tc};
        for (int w = 0; w < 2; ++w) {
            double tt;
            uint32_t ttri;
            closest_hit_tree(trees[w], m, o, d, &tt, &ttri);
            if (!(tt == bt && ttri == btri)) {
                ++mismatches;
            }
        }
        hits += isfinite(bt);
    }
    CHECK_EQ(mismatches, 0);
    CHECK_GT(hits, 100);
    bvh_destroy(tc);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_collapsed_tracking(void) {
    mesh *m = soup_random(3000, 17, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    double collapsed0;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_collapse_cost(t, &cc, &collapsed0, &err), &err);
    bvh_optimize_config c = test_config();
    c.track_collapsed = &cc;
    c.target_cost = 0.98 * collapsed0;
    bvh_optimize_result r;
    bvh_trace *tr = NULL;
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_TARGET_COST);
    CHECK_NEAR(r.collapsed_before, collapsed0, 1e-12);
    CHECK_DBL_LE(r.collapsed_after, c.target_cost);
    uint32_t n = bvh_trace_count(tr);
    CHECK_NEAR(bvh_trace_points(tr)[n - 1].collapsed_cost, r.collapsed_after, 1e-12);
    CHECK_DBL_GT(bvh_trace_points(tr)[n - 2].collapsed_cost, c.target_cost);
    /* The tracked value is what the collapse then really gives. */
    CHECK_OK(bvh_collapse(t, &cc, &err), &err);
    CHECK_NEAR(bvh_cost_sah(t, NULL), r.collapsed_after, 1e-12);
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_collapsed_sampling_schedule(void) {
    mesh *m = soup_random(3000, 18, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    bvh_optimize_config c = test_config();
    c.track_collapsed = &cc;
    /* The sampling schedule belongs to moves judged by the area sum; judged by the
     * collapsed cost (the default), every batch holds it (test_accept_collapsed). */
    c.accept_collapsed = false;
    c.max_batches = 23;
    c.converge_batches = 0;
    bvh_optimize_result r;
    bvh_trace *tr = NULL;
    CHECK_OK(bvh_trace_create(&tr, NULL), (bo_error *)NULL);
    CHECK_OK(bvh_optimize(t, &c, &r, tr, NULL), (bo_error *)NULL);
    const bvh_trace_point *p = bvh_trace_points(tr);
    CHECK_EQ(bvh_trace_count(tr), 24);
    for (uint32_t i = 0; i < bvh_trace_count(tr); ++i) {
        bool sampled = i <= 8 || i % 5 == 0;
        CHECK_EQ(!isnan(p[i].collapsed_cost), sampled);
    }
    /* The returned tree is the best sampled one, and the final state was costed too. */
    double best = (double)INFINITY;
    for (uint32_t i = 0; i < bvh_trace_count(tr); ++i) {
        if (!isnan(p[i].collapsed_cost) && p[i].collapsed_cost < best) {
            best = p[i].collapsed_cost;
        }
    }
    CHECK_DBL_LE(r.collapsed_after, best);
    CHECK_OK(bvh_collapse(t, &cc, NULL), (bo_error *)NULL);
    CHECK_NEAR(bvh_cost_sah(t, NULL), r.collapsed_after, 1e-12);
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Moves judged by the collapsed cost: it is exact after every batch (validate_each_batch
 * compares the kept plan with one from scratch), never rises, and the returned tree is
 * the last one, whose collapse gives exactly the reported cost. */
static void accept_collapsed_check(const char *what, mesh *m, bvh_builder b) {
    bvh_tree *t = test_build_tree(m, b);
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    bvh_optimize_config c = test_config();
    CHECK(c.accept_collapsed); /* the default */
    c.track_collapsed = &cc;
    c.max_batches = 40;
    bvh_optimize_result r;
    bvh_trace *tr = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    const bvh_trace_point *p = bvh_trace_points(tr);
    uint32_t n = bvh_trace_count(tr);
    CHECK_EQ(n, r.batches + 1);
    for (uint32_t i = 0; i < n; ++i) {
        CHECK(!isnan(p[i].collapsed_cost));
        if (i > 0 && !(p[i].collapsed_cost <= p[i - 1].collapsed_cost)) {
            fprintf(stderr, "%s: batch %u raised the collapsed cost %.17g -> %.17g\n", what, i,
                    p[i - 1].collapsed_cost, p[i].collapsed_cost);
            CHECK_DBL_LE(p[i].collapsed_cost, p[i - 1].collapsed_cost);
        }
    }
    CHECK_DBL_EQ(r.collapsed_before, p[0].collapsed_cost);
    CHECK_DBL_EQ(r.collapsed_after, p[n - 1].collapsed_cost);
    CHECK_DBL_LE(r.collapsed_after, r.collapsed_before);
    CHECK_OK(bvh_collapse(t, &cc, &err), &err);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    CHECK_NEAR(bvh_cost_sah(t, NULL), r.collapsed_after, 1e-12);
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_accept_collapsed(void) {
    for (int b = 0; b < 3; ++b) {
        accept_collapsed_check("random", soup_random(3000, 19 + (uint64_t)b, 50.0, 3.0),
                               (bvh_builder)b);
    }
    accept_collapsed_check("flat grid", soup_grid(30, 0.5, 0.0), BVH_BUILDER_SWEEP);
    accept_collapsed_check("stadium", soup_stadium(3000, 22), BVH_BUILDER_MEDIAN);
    accept_collapsed_check("one centroid", soup_one_centroid(3000, 23), BVH_BUILDER_SWEEP);
    accept_collapsed_check("identical", soup_identical(2000), BVH_BUILDER_SWEEP);
    /* A median tree of a random soup: judged by the collapsed cost, the collapsed result
     * gains at least what the area rule gains (here 40 batches each; seed fixed). */
    mesh *m = soup_random(3000, 24, 50.0, 3.0);
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    double after[2];
    for (int a = 0; a < 2; ++a) {
        bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
        bvh_optimize_config c = test_config();
        c.track_collapsed = &cc;
        c.accept_collapsed = a == 1;
        c.max_batches = 40;
        c.converge_batches = 0;
        bvh_optimize_result r;
        CHECK_OK(bvh_optimize(t, &c, &r, NULL, NULL), (bo_error *)NULL);
        after[a] = r.collapsed_after;
        bvh_destroy(t);
    }
    CHECK_DBL_LT(after[1], after[0]);
    mesh_destroy(m);
}

/* The search started from a hint is as exact as the one without, whatever the hint. */
static void test_search_from_hint_exact(void) {
    uint64_t s = 91;
    for (int trial = 0; trial < 100; ++trial) {
        uint32_t n = 2 + (uint32_t)(bo_test_rand01(&s) * 60);
        mesh *m = trial % 4 == 3 ? soup_grid(6, 0.5, 0.0) : soup_random(n, 900 + (uint64_t)trial,
                                                                          10.0, 2.0);
        bvh_tree *t = test_build_tree(m, (bvh_builder)(trial % 3));
        bvh__search_heap heap;
        heap.items = malloc(sizeof(bvh__heap_entry) * bvh_n_nodes(t));
        heap.cap = bvh_n_nodes(t);
        for (int q = 0; q < 10; ++q) {
            aabb x;
            for (int k = 0; k < 3; ++k) {
                float a = (float)(bo_test_rand01(&s) * 12 - 1);
                float w = (float)(bo_test_rand01(&s) * (q < 5 ? 1.0 : 8.0));
                x.min[k] = a;
                x.max[k] = trial % 4 == 3 && k == 2 ? a : a + w; /* flat boxes tie often */
            }
            double plain, hinted;
            bvh__find_insertion(t, &x, &heap, &plain);
            uint32_t hint = (uint32_t)(bo_test_rand01(&s) * bvh_n_nodes(t)) % bvh_n_nodes(t);
            uint32_t y = bvh__find_insertion_from(t, &x, hint, &heap, &hinted);
            CHECK_NEAR(hinted, plain, 1e-12);
            CHECK_NEAR(insertion_cost_exhaustive(t, y, &x), plain, 1e-12);
        }
        free(heap.items);
        bvh_destroy(t);
        mesh_destroy(m);
    }
}

/* Random batches drawn by node id: distinct candidates, the same for the same seed. */
static void test_random_batch_by_id(void) {
    mesh *m = soup_random(4000, 31, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    uint32_t nn = bvh_n_nodes(t);
    bvh__selector sel = {0};
    sel.measure = malloc(sizeof(double) * nn);
    sel.cand = malloc(sizeof(uint32_t) * nn);
    sel.cap = nn;
    sel.pick_mark = calloc(nn, sizeof(uint32_t));
    uint32_t *out = malloc(sizeof(uint32_t) * nn);
    uint32_t *seen = calloc(nn, sizeof(uint32_t));
    uint64_t rng = 5;
    for (uint32_t round = 1; round <= 20; ++round) {
        uint32_t k = bvh__select_batch(t, &sel, BVH_SELECT_RANDOM, 40, &rng, out);
        CHECK_EQ(k, 40);
        for (uint32_t i = 0; i < k; ++i) {
            CHECK(!bvh_node_is_leaf(t, out[i]));
            uint32_t parent = bvh_node_parent(t, out[i]);
            CHECK(parent != BVH_NONE && bvh_node_parent(t, parent) != BVH_NONE);
            CHECK(seen[out[i]] != round); /* no node twice in a batch */
            seen[out[i]] = round;
        }
    }
    free(seen);
    free(out);
    free(sel.pick_mark);
    free(sel.cand);
    free(sel.measure);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Skipping settled nodes: every batch valid (with kept measures checked against fresh
 * ones by validate_each_batch); with the measure alone it gets further than the measure's
 * fixed point; and the random_below switch comes no later than without it. */
static void test_skip_settled_and_random_below(void) {
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    mesh *soups[3] = {soup_random(3000, 41, 50.0, 3.0), soup_grid(30, 0.5, 0.0),
                      soup_stadium(3000, 42)};
    for (int i = 0; i < 3; ++i) {
        double after[2];
        for (int skip = 0; skip < 2; ++skip) {
            bvh_tree *t =
                test_build_tree(soups[i], i == 2 ? BVH_BUILDER_MEDIAN : BVH_BUILDER_SWEEP);
            bvh_optimize_config c = test_config();
            c.track_collapsed = &cc;
            c.skip_settled = skip == 1;
            c.random_after = 0; /* the measure alone */
            c.converge_batches = 5;
            c.max_batches = 200;
            bvh_optimize_result r;
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(bvh_optimize(t, &c, &r, NULL, &err), &err);
            CHECK_OK(bvh_validate_mesh(t, soups[i], &err), &err);
            after[skip] = r.collapsed_after;
            bvh_destroy(t);
        }
        if (i == 0) {
            CHECK_DBL_LT(after[1], after[0]);
        } else {
            CHECK_DBL_LE(after[1], after[0] * (1 + 1e-9));
        }
        uint32_t sw[2];
        for (int rb = 0; rb < 2; ++rb) {
            bvh_tree *t = test_build_tree(soups[i], BVH_BUILDER_MEDIAN);
            bvh_optimize_config c = test_config();
            c.track_collapsed = &cc;
            c.random_below = rb ? 0.05 : 0.0;
            c.max_batches = 60;
            bvh_optimize_result r;
            CHECK_OK(bvh_optimize(t, &c, &r, NULL, NULL), (bo_error *)NULL);
            sw[rb] = r.switched_to_random ? r.switch_batch : 1000;
            bvh_destroy(t);
        }
        CHECK_LE(sw[1], sw[0]);
        mesh_destroy(soups[i]);
    }
    bvh_optimize_config c = test_config();
    mesh *m = soup_random(100, 43, 10.0, 2.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    c.random_below = (double)NAN;
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, NULL), BO_ERR_INVALID_ARG);
    c.random_below = -0.5;
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, NULL), BO_ERR_INVALID_ARG);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_trace_decimate(void) {
    bvh_trace *tr = NULL;
    CHECK_OK(bvh_trace_create(&tr, NULL), (bo_error *)NULL);
    for (uint32_t i = 0; i <= 5000; ++i) {
        double c = 100.0 + 50.0 * exp(-(double)i / 300.0);
        bvh_trace_point p = {i, 0.001 * i, c, c, 10, 0.0, (double)NAN, (double)NAN};
        CHECK_OK(bvh_trace_append(tr, &p, NULL), (bo_error *)NULL);
    }
    bvh_trace_point out[300];
    uint32_t n = bvh_trace_decimate(tr, 300, out);
    CHECK_LE(n, 300);
    CHECK_GE(n, 100);
    CHECK_EQ(out[0].batch, 0);
    CHECK_EQ(out[n - 1].batch, 5000);
    for (uint32_t i = 1; i < n; ++i) {
        CHECK_GT(out[i].batch, out[i - 1].batch);
    }
    bvh_trace_destroy(tr);
}

/* An undone move leaves every node bit for bit as it was, with the boxes put back from
 * the mover's log, and as well when the log overflows (the undo then refits). */
static void test_undo_restores_nodes(void) {
    for (int b = 0; b < 3; ++b) {
        for (int small_log = 0; small_log < 2; ++small_log) {
            mesh *m = soup_random(2000, 61 + (uint64_t)b, 50.0, 3.0);
            bvh_tree *t = test_build_tree(m, (bvh_builder)b);
            uint32_t nn = bvh_n_nodes(t);
            bvh_node *before = malloc(sizeof(bvh_node) * nn);
            bvh__mover mv;
            CHECK_EQ(bvh__mover_init(&mv, nn), BO_OK);
            mv.cap_box = small_log ? 2 : BVH__BOX_LOG_MAX;
            uint32_t n_undone = 0, n_kept = 0;
            for (uint32_t id = 0; id < nn; ++id) {
                memcpy(before, t->nodes, sizeof(bvh_node) * nn);
                uint32_t root = t->root;
                bool applied, kept;
                bvh__move_node(t, &mv, id, &applied, &kept);
                if (applied && !kept) {
                    ++n_undone;
                    CHECK_EQ(t->root, root);
                    CHECK(memcmp(before, t->nodes, sizeof(bvh_node) * nn) == 0);
                }
                n_kept += kept;
            }
            CHECK_GT(n_undone, 0);
            CHECK_GT(n_kept, 0);
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
            bvh__mover_free(&mv);
            free(before);
            bvh_destroy(t);
            mesh_destroy(m);
        }
    }
}

/* The measure-based selection on kept measures and the kept list of nodes above the
 * floor picks the same batch, in the same order, as one from measures computed afresh,
 * batch after batch of moves and for several batch sizes. */
static void test_kept_selection_matches_fresh(void) {
    for (int b = 0; b < 3; ++b) {
        mesh *m = soup_random(3000, 71 + (uint64_t)b, 50.0, 3.0);
        bvh_tree *t = test_build_tree(m, (bvh_builder)b);
        uint32_t nn = bvh_n_nodes(t);
        double *settled = malloc(sizeof(double) * nn);
        for (uint32_t i = 0; i < nn; ++i) {
            settled[i] = -1.0;
        }
        bvh__dirty_set dirty[2];
        bvh__selector sel[2];
        memset(sel, 0, sizeof sel);
        for (int s = 0; s < 2; ++s) {
            dirty[s].ids = malloc(sizeof(uint32_t) * nn);
            dirty[s].mark = calloc(nn, sizeof(uint32_t));
            dirty[s].n = 0;
            dirty[s].stamp = 1;
            dirty[s].all = true;
            sel[s].measure = malloc(sizeof(double) * nn);
            sel[s].cand = malloc(sizeof(uint32_t) * nn);
            sel[s].cap = nn;
            sel[s].settled = settled;
            sel[s].dirty = &dirty[s];
            sel[s].node_measure = malloc(sizeof(double) * nn);
        }
        /* sel[0] keeps everything; sel[1] recomputes every measure and scans every node. */
        sel[0].above = malloc(sizeof(uint32_t) * nn);
        sel[0].in_above = calloc(nn, 1);
        bvh__mover mv;
        CHECK_EQ(bvh__mover_init(&mv, nn), BO_OK);
        mv.settled = settled;
        mv.dirty = &dirty[0];
        uint32_t *out[2] = {malloc(sizeof(uint32_t) * nn), malloc(sizeof(uint32_t) * nn)};
        uint64_t rng = 3;
        bvh_select_measure last_measure = BVH_SELECT_COMBINED;
        uint32_t n_list_kept = 0; /* batches after which the kept list stood */
        for (uint32_t round = 0; round < 60; ++round) {
            uint32_t k = round < 30 ? 12 : 5 + (round % 4) * 20;
            bvh_select_measure measure = round % 10 == 9 ? BVH_SELECT_AREA : BVH_SELECT_COMBINED;
            if (measure != last_measure) {
                dirty[0].all = true; /* the kept measures are of the other kind */
            }
            last_measure = measure;
            dirty[1].all = true;
            uint32_t n0 = bvh__select_batch(t, &sel[0], measure, k, &rng, out[0]);
            uint32_t n1 = bvh__select_batch(t, &sel[1], measure, k, &rng, out[1]);
            n_list_kept += sel[0].above_valid;
            CHECK_EQ(n0, n1);
            for (uint32_t i = 0; i < n0 && i < n1; ++i) {
                CHECK_EQ(out[0][i], out[1][i]);
            }
            for (uint32_t i = 0; i < n0; ++i) {
                bool applied, kept;
                bvh__move_node(t, &mv, out[0][i], &applied, &kept);
            }
        }
        CHECK_GT(n_list_kept, 10);
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        free(out[1]);
        free(out[0]);
        bvh__mover_free(&mv);
        free(sel[0].in_above);
        free(sel[0].above);
        for (int s = 0; s < 2; ++s) {
            free(sel[s].node_measure);
            free(sel[s].cand);
            free(sel[s].measure);
            free(dirty[s].mark);
            free(dirty[s].ids);
        }
        free(settled);
        bvh_destroy(t);
        mesh_destroy(m);
    }
}

/* Runs the parallel mode on a copy of `src` with n_threads; returns the tree. */
static bvh_tree *run_parallel(const mesh *m, bvh_builder b, bvh_optimize_config c,
                              uint32_t n_threads, bvh_optimize_result *r, bvh_trace *tr) {
    bvh_tree *t = test_build_tree(m, b);
    c.parallel = n_threads < 2; /* threads >= 2 alone turns it on */
    c.threads = n_threads;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_optimize(t, &c, r, tr, &err), &err);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    CHECK(r->parallel);
    CHECK_EQ(r->threads, n_threads < 2 ? 1u : n_threads);
    return t;
}

/* The batch-parallel mode: the same tree, bit for bit, and the same run for 1, 2 and 3
 * threads, valid after every batch, never worse than the input. */
static void test_parallel_same_for_any_thread_count(void) {
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    for (int v = 0; v < 6; ++v) {
        mesh *m = soup_random(3000, 300 + (uint64_t)v, 50.0, 3.0);
        bvh_builder b = v % 2 ? BVH_BUILDER_SWEEP : BVH_BUILDER_MEDIAN;
        bvh_optimize_config c = test_config();
        c.select = v < 2 ? BVH_SELECT_COMBINED : v < 4 ? BVH_SELECT_RANDOM : BVH_SELECT_AREA;
        c.max_batches = 30;
        c.seed = 7 + (uint64_t)v;
        if (v >= 2) {
            c.track_collapsed = &cc;
            c.accept_collapsed = v != 3;
        }
        bvh_optimize_result r[3];
        bvh_trace *tr[3] = {NULL, NULL, NULL};
        bvh_tree *t[3];
        for (uint32_t k = 0; k < 3; ++k) {
            CHECK_OK(bvh_trace_create(&tr[k], NULL), (bo_error *)NULL);
            t[k] = run_parallel(m, b, c, k + 1, &r[k], tr[k]);
        }
        CHECK_DBL_LE(r[0].cost_after, r[0].cost_before);
        if (c.track_collapsed) {
            CHECK_DBL_LE(r[0].collapsed_after, r[0].collapsed_before);
        }
        CHECK_GT(r[0].moves_kept, 0);
        /* Both kinds of move happen: applied to the probed place, and searched again
         * after a conflict. */
        CHECK_GT(r[0].moves_redone, 0);
        CHECK_LT(r[0].moves_redone, r[0].moves_tried);
        const bvh_trace_point *p0 = bvh_trace_points(tr[0]);
        for (uint32_t i = 1; i < bvh_trace_count(tr[0]); ++i) {
            if (c.track_collapsed && c.accept_collapsed) {
                CHECK_DBL_LE(p0[i].collapsed_cost, p0[i - 1].collapsed_cost);
            } else if (!c.track_collapsed) {
                CHECK_DBL_LE(p0[i].cost, p0[i - 1].cost * (1.0 + 1e-12));
            }
        }
        for (uint32_t k = 1; k < 3; ++k) {
            CHECK_EQ(bvh_root(t[k]), bvh_root(t[0]));
            CHECK_EQ(bvh_n_nodes(t[k]), bvh_n_nodes(t[0]));
            CHECK(memcmp(t[k]->nodes, t[0]->nodes, sizeof(bvh_node) * t[0]->n_nodes) == 0);
            CHECK_DBL_EQ(r[k].cost_after, r[0].cost_after);
            CHECK_DBL_EQ(r[k].collapsed_after, r[0].collapsed_after);
            CHECK_EQ(r[k].batches, r[0].batches);
            CHECK_EQ(r[k].moves_tried, r[0].moves_tried);
            CHECK_EQ(r[k].moves_kept, r[0].moves_kept);
            CHECK_EQ(r[k].moves_redone, r[0].moves_redone);
            CHECK_EQ(bvh_trace_count(tr[k]), bvh_trace_count(tr[0]));
            const bvh_trace_point *pk = bvh_trace_points(tr[k]);
            for (uint32_t i = 0; i < bvh_trace_count(tr[0]); ++i) {
                CHECK_DBL_EQ(pk[i].cost, p0[i].cost);
                CHECK_EQ(pk[i].nodes_moved, p0[i].nodes_moved);
            }
        }
        for (uint32_t k = 0; k < 3; ++k) {
            bvh_trace_destroy(tr[k]);
            bvh_destroy(t[k]);
        }
        mesh_destroy(m);
    }
}

/* The sequential default is untouched: threads 0 and 1 without `parallel` are the
 * sequential algorithm, reported as such; too many threads is refused. */
static void test_parallel_off_by_default(void) {
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    CHECK(!c.parallel);
    CHECK_EQ(c.threads, 0);
    mesh *m = soup_random(2500, 9, 50.0, 3.0);
    bvh_tree *a = test_build_tree(m, BVH_BUILDER_MEDIAN),
             *b = test_build_tree(m, BVH_BUILDER_MEDIAN);
    c = test_config();
    c.max_batches = 20;
    bvh_optimize_result ra, rb;
    CHECK_OK(bvh_optimize(a, &c, &ra, NULL, NULL), (bo_error *)NULL);
    c.threads = 1;
    CHECK_OK(bvh_optimize(b, &c, &rb, NULL, NULL), (bo_error *)NULL);
    CHECK(!ra.parallel && !rb.parallel);
    CHECK_EQ(ra.threads, 1);
    CHECK_EQ(ra.moves_redone, 0);
    CHECK_EQ(bvh_root(a), bvh_root(b));
    CHECK(memcmp(a->nodes, b->nodes, sizeof(bvh_node) * a->n_nodes) == 0);
    c.threads = 65;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(bvh_optimize(b, &c, NULL, NULL, &err), BO_ERR_LIMIT);
    bvh_destroy(a);
    bvh_destroy(b);
    mesh_destroy(m);
}

/* A probe leaves the tree as it was, bit for bit, and applying its targets gives the
 * tree the searching move gives. */
static void test_probe_then_apply_matches_move(void) {
    for (int b = 0; b < 3; ++b) {
        mesh *m = soup_random(1500, 81 + (uint64_t)b, 50.0, 3.0);
        bvh_tree *t = test_build_tree(m, (bvh_builder)b), *u = test_build_tree(m, (bvh_builder)b);
        uint32_t nn = bvh_n_nodes(t);
        bvh_node *before = malloc(sizeof(bvh_node) * nn);
        bvh__mover mv[2];
        for (int k = 0; k < 2; ++k) {
            CHECK_EQ(bvh__mover_init(&mv[k], nn), BO_OK);
        }
        uint32_t n_moved = 0;
        for (uint32_t id = 0; id < nn; ++id) {
            memcpy(before, t->nodes, sizeof(bvh_node) * nn);
            uint32_t root = t->root, y1, y2;
            bool applied, identity, applied2, kept, kept2;
            double d = bvh__move_probe(t, &mv[0], id, &applied, &y1, &y2, &identity);
            CHECK_EQ(t->root, root);
            CHECK(memcmp(before, t->nodes, sizeof(bvh_node) * nn) == 0);
            double d2 = bvh__move_node(u, &mv[1], id, &applied2, &kept2);
            CHECK_EQ(applied, applied2);
            if (!applied) {
                continue;
            }
            double d1 = bvh__move_node_to(t, &mv[0], id, y1, y2, &applied, &kept);
            CHECK_EQ(kept, kept2);
            CHECK_DBL_EQ(d1, d2);
            CHECK_DBL_EQ(d1, kept ? d : 0.0);
            CHECK_EQ(t->root, u->root);
            CHECK(memcmp(t->nodes, u->nodes, sizeof(bvh_node) * nn) == 0);
            n_moved += kept && !identity;
        }
        CHECK_GT(n_moved, 0);
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        for (int k = 0; k < 2; ++k) {
            bvh__mover_free(&mv[k]);
        }
        free(before);
        bvh_destroy(t);
        bvh_destroy(u);
        mesh_destroy(m);
    }
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_validates_every_batch_all_measures),
        BO_TEST(test_stop_batch_limit),
        BO_TEST(test_stop_target_cost),
        BO_TEST(test_stop_time_limit),
        BO_TEST(test_stop_converged_and_switch),
        BO_TEST(test_cancel_by_callback),
        BO_TEST(test_seeded_runs_identical),
        BO_TEST(test_search_matches_exhaustive),
        BO_TEST(test_measure_combined),
        BO_TEST(test_degenerate_scenes),
        BO_TEST(test_rejects_collapsed_tree),
        BO_TEST(test_rays_match_brute_force),
        BO_TEST(test_collapsed_tracking),
        BO_TEST(test_collapsed_sampling_schedule),
        BO_TEST(test_accept_collapsed),
        BO_TEST(test_search_from_hint_exact),
        BO_TEST(test_random_batch_by_id),
        BO_TEST(test_skip_settled_and_random_below),
        BO_TEST(test_trace_decimate),
        BO_TEST(test_undo_restores_nodes),
        BO_TEST(test_kept_selection_matches_fresh),
        BO_TEST(test_parallel_same_for_any_thread_count),
        BO_TEST(test_parallel_off_by_default),
        BO_TEST(test_probe_then_apply_matches_move)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
