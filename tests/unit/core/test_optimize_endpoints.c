/* The SAH-EP objective: the end-point grid's counts against brute force, monotonicity
 * of the measure, the exactness of the search under it, w = 0 against the SAH
 * objective, the optimizer's invariants under it, its config errors, and degenerate
 * inputs. White-box through core's private headers. */
#include "check.h"
#include "core/build.h"
#include "core/cost.h"
#include "core/optimize.h"
#include "optimize_endpoints_internal.h"
#include "optimize_internal.h"
#include "soup.h"
#include "test_tree.h"

#include <math.h>
#include <string.h>

static uint64_t brute_count(const float *xyz, uint32_t n, const aabb *b) {
    uint64_t c = 0;
    for (uint32_t i = 0; i < n; ++i) {
        const float *p = xyz + 3 * (size_t)i;
        bool in = true;
        for (int a = 0; a < 3; ++a) {
            in = in && p[a] >= b->min[a] && p[a] <= b->max[a];
        }
        c += in;
    }
    return c;
}

static double brute_weight(const float *xyz, const float *w, uint32_t n, const aabb *b) {
    double s = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        const float *p = xyz + 3 * (size_t)i;
        bool in = true;
        for (int a = 0; a < 3; ++a) {
            in = in && p[a] >= b->min[a] && p[a] <= b->max[a];
        }
        s += in ? (double)w[i] : 0.0;
    }
    return s;
}

/* Points on [0, 32]^3 (corners included), 512 target cells: an 8^3 grid of side 4.
 * Other points sit strictly inside cells, so a box from a cell's lower face to just
 * below the next cell holds exactly the points of its cells. */
static void test_grid_count_exact_on_cells(void) {
    const uint32_t n = 4000;
    float *xyz = malloc(sizeof(float) * 3 * n);
    float *w = malloc(sizeof(float) * n);
    uint64_t s = 3;
    for (uint32_t i = 0; i < n; ++i) {
        for (int a = 0; a < 3; ++a) {
            int cell = (int)(bo_test_rand01(&s) * 8), inside = 1 + (int)(bo_test_rand01(&s) * 3);
            float v = (float)(4 * cell + inside);
            xyz[3 * i + (uint32_t)a] = i == 0 ? 0.0f : i == 1 ? 32.0f : v;
        }
        w[i] = (float)(0.25 + bo_test_rand01(&s));
    }
    bvh_end_points pts = {xyz, NULL, n};
    bvh__ep_grid g;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh__ep_grid_build(&g, &pts, NULL, 512, &err), &err);
    CHECK_EQ(g.res[0], 8);
    CHECK_EQ(g.res[1], 8);
    CHECK_EQ(g.res[2], 8);
    CHECK_EQ(g.total, n);
    bvh_end_points wpts = {xyz, w, n};
    bvh__ep_grid gw;
    CHECK_OK(bvh__ep_grid_build(&gw, &wpts, NULL, 512, &err), &err);
    for (int q = 0; q < 3000; ++q) {
        aabb b;
        for (int a = 0; a < 3; ++a) {
            int c0 = (int)(bo_test_rand01(&s) * 8), c1 = (int)(bo_test_rand01(&s) * 8);
            int lo = c0 < c1 ? c0 : c1, hi = c0 < c1 ? c1 : c0;
            b.min[a] = (float)(4 * lo);
            b.max[a] = hi == 7 ? 32.0f : (float)(4 * (hi + 1)) - 0.5f;
        }
        CHECK_EQ((uint64_t)bvh__ep_quanta(&g, &b), brute_count(xyz, n, &b));
        CHECK_DBL_EQ(bvh__ep_weight(&g, &b), (double)brute_count(xyz, n, &b));
        /* Weights kept to 20 bits of the largest: within half a quantum a point. */
        double want = brute_weight(xyz, w, n, &b);
        CHECK_NEAR(bvh__ep_weight(&gw, &b), want, 0.5 * gw.unit * (double)n + 1e-12);
    }
    bvh__ep_grid_free(&gw);
    bvh__ep_grid_free(&g);
    free(w);
    free(xyz);
}

/* Any box, inside, straddling or outside the grid, counts at least its points. */
static void test_grid_count_conservative(void) {
    const uint32_t n = 3000;
    float *xyz = malloc(sizeof(float) * 3 * n);
    uint64_t s = 5;
    for (uint32_t i = 0; i < n; ++i) {
        for (int a = 0; a < 3; ++a) {
            /* Clusters and repeats: a tenth of the points share one position. */
            double v = i % 10 == 0 ? 1.25 : bo_test_rand01(&s) * 10.0 - 3.0;
            xyz[3 * i + (uint32_t)a] = (float)(a == 1 ? v * v : v);
        }
    }
    const uint32_t caps[] = {1, 7, 100, BVH__EP_MAX_CELLS};
    for (size_t c = 0; c < sizeof caps / sizeof caps[0]; ++c) {
        bvh_end_points pts = {xyz, NULL, n};
        bvh__ep_grid g;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh__ep_grid_build(&g, &pts, NULL, caps[c], &err), &err);
        CHECK_LE((uint64_t)g.res[0] * g.res[1] * g.res[2], (uint64_t)caps[c]);
        for (int q = 0; q < 4000; ++q) {
            aabb b;
            for (int a = 0; a < 3; ++a) {
                double x0 = bo_test_rand01(&s) * 16.0 - 6.0, x1 = x0 + bo_test_rand01(&s) * 6.0;
                b.min[a] = (float)(a == 1 ? x0 * fabs(x0) : x0);
                b.max[a] = (float)(a == 1 ? x1 * fabs(x1) : x1);
                if (b.min[a] > b.max[a]) {
                    float t = b.min[a];
                    b.min[a] = b.max[a];
                    b.max[a] = t;
                }
            }
            CHECK_GE((uint64_t)bvh__ep_quanta(&g, &b), brute_count(xyz, n, &b));
        }
        aabb all = {{-INFINITY, -INFINITY, -INFINITY}, {INFINITY, INFINITY, INFINITY}};
        CHECK_EQ(bvh__ep_quanta(&g, &all), n);
        aabb empty = {{1, 1, 1}, {0, 0, 0}};
        CHECK_EQ(bvh__ep_quanta(&g, &empty), 0);
        aabb outside = {{200, 200, 200}, {300, 300, 300}};
        CHECK_EQ(bvh__ep_quanta(&g, &outside), 0);
        bvh__ep_grid_free(&g);
    }
    free(xyz);
}

/* m' of a box never exceeds that of a box around it (the search's bounds). */
static void test_measure_monotone(void) {
    const uint32_t n = 2000;
    float *xyz = malloc(sizeof(float) * 3 * n);
    float *w = malloc(sizeof(float) * n);
    uint64_t s = 9;
    for (uint32_t i = 0; i < 3 * n; ++i) {
        xyz[i] = (float)(bo_test_rand01(&s) * 20.0);
    }
    for (uint32_t i = 0; i < n; ++i) {
        w[i] = (float)bo_test_rand01(&s);
    }
    const double shares[] = {0.0, 0.3, 0.9, 1.0};
    for (int weighted = 0; weighted < 2; ++weighted) {
        bvh_end_points pts = {xyz, weighted ? w : NULL, n};
        bvh__ep_grid g;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh__ep_grid_build(&g, &pts, NULL, BVH__EP_MAX_CELLS, &err), &err);
        for (size_t k = 0; k < sizeof shares / sizeof shares[0]; ++k) {
            bvh__ep_grid_set_share(&g, shares[k], 2400.0);
            uint32_t grew = 0;
            for (int q = 0; q < 20000; ++q) {
                aabb a, b;
                for (int d = 0; d < 3; ++d) {
                    a.min[d] = (float)(bo_test_rand01(&s) * 24.0 - 2.0);
                    a.max[d] = a.min[d] + (float)(bo_test_rand01(&s) * (q % 2 ? 0.2 : 8.0));
                    b.min[d] = a.min[d] - (float)(bo_test_rand01(&s) * (q % 3 ? 0.05 : 3.0));
                    b.max[d] = a.max[d] + (float)(bo_test_rand01(&s) * (q % 3 ? 0.05 : 3.0));
                }
                double ma = bvh__ep_measure(&g, &a), mb = bvh__ep_measure(&g, &b);
                CHECK_DBL_LE(ma, mb);
                CHECK_DBL_LE(bvh__ep_half_measure(&g, &a, aabb_half_area(&a)),
                             bvh__ep_half_measure(&g, &b, aabb_half_area(&b)));
                grew += mb > ma;
            }
            CHECK_GT(grew, 1000); /* the boxes compared do differ */
        }
        /* w = 0: the area, bit for bit. */
        bvh__ep_grid_set_share(&g, 0.0, 2400.0);
        aabb box = {{1, 2, 3}, {4.5f, 6, 7.25f}};
        CHECK_DBL_EQ(bvh__ep_measure(&g, &box), aabb_area(&box));
        bvh__ep_grid_free(&g);
    }
    free(w);
    free(xyz);
}

/* m'(Y u x) + sum over ancestors A of Y of [m'(A u x) - m'(A)]. */
static double insertion_cost_exhaustive(const bvh_tree *t, const bvh__ep_grid *g, uint32_t y,
                                        const aabb *x) {
    aabb u = aabb_union(t->nodes[y].box, *x);
    double c = bvh__ep_measure(g, &u);
    for (uint32_t a = t->nodes[y].parent; a != BVH_NONE; a = t->nodes[a].parent) {
        aabb ua = aabb_union(t->nodes[a].box, *x);
        c += bvh__ep_measure(g, &ua) - bvh__ep_measure(g, &t->nodes[a].box);
    }
    return c;
}

/* The branch and bound stays exact under m' (with and without a hint). */
static void test_search_matches_exhaustive(void) {
    uint64_t s = 21;
    for (int trial = 0; trial < 120; ++trial) {
        uint32_t n = 2 + (uint32_t)(bo_test_rand01(&s) * 80);
        mesh *m = soup_random(n, 900 + (uint64_t)trial, 10.0, 2.0);
        bvh_tree *t = test_build_tree(m, (bvh_builder)(trial % 3));
        const uint32_t n_pts = 1 + (uint32_t)(bo_test_rand01(&s) * 400);
        float *xyz = malloc(sizeof(float) * 3 * n_pts);
        for (uint32_t i = 0; i < 3 * n_pts; ++i) {
            xyz[i] = (float)(bo_test_rand01(&s) * 10.0);
        }
        bvh_end_points pts = {xyz, NULL, n_pts};
        bvh__ep_grid g;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh__ep_grid_build(&g, &pts, &t->nodes[t->root].box, BVH__EP_MAX_CELLS, &err),
                 &err);
        bvh__ep_grid_set_share(&g, trial % 4 == 3 ? 1.0 : 0.6, bvh__node_area(&t->nodes[t->root]));
        bvh__search_heap heap;
        heap.items = malloc(sizeof(bvh__heap_entry) * bvh_n_nodes(t));
        heap.cap = bvh_n_nodes(t);
        for (int q = 0; q < 10; ++q) {
            aabb x;
            for (int k = 0; k < 3; ++k) {
                float a = (float)(bo_test_rand01(&s) * 12 - 1);
                x.min[k] = a;
                x.max[k] = a + (float)(bo_test_rand01(&s) * (q < 5 ? 1.0 : 8.0));
            }
            double best = (double)INFINITY;
            for (uint32_t i = 0; i < bvh_n_nodes(t); ++i) {
                double c = insertion_cost_exhaustive(t, &g, i, &x);
                best = c < best ? c : best;
            }
            uint32_t hint = (uint32_t)(bo_test_rand01(&s) * bvh_n_nodes(t));
            double got;
            uint32_t y =
                bvh__find_insertion_ep_from(t, &g, &x, q % 2 ? hint : BVH_NONE, &heap, &got);
            double tol = 1e-9 * (best > 1.0 ? best : 1.0);
            CHECK_NEAR(got, best, tol);
            CHECK_NEAR(insertion_cost_exhaustive(t, &g, y, &x), best, tol);
        }
        free(heap.items);
        bvh__ep_grid_free(&g);
        free(xyz);
        bvh_destroy(t);
        mesh_destroy(m);
    }
}

/* End points on the mesh's triangles (a vertex and the centroid of each of a share of
 * them), as a camera's hits would be, plus some away from it. */
static float *points_on_mesh(const mesh *m, uint32_t *n_out, uint64_t seed) {
    const float *pos = mesh_positions(m);
    const uint32_t n_tri = mesh_n_triangles(m);
    const uint32_t *idx = mesh_indices(m);
    float *xyz = malloc(sizeof(float) * 3 * (2 * (size_t)n_tri + 16));
    uint64_t s = seed;
    uint32_t n = 0;
    for (uint32_t t = 0; t < n_tri; ++t) {
        /* Denser on one side, as a camera sees one side more than the other. */
        const float *v0 = pos + 3 * (size_t)idx[3 * t];
        if (bo_test_rand01(&s) > (v0[0] > pos[0] ? 0.8 : 0.2)) {
            continue;
        }
        for (int a = 0; a < 3; ++a) {
            float c = 0.0f;
            for (int v = 0; v < 3; ++v) {
                c += pos[3 * (size_t)idx[3 * t + (uint32_t)v] + (uint32_t)a] / 3.0f;
            }
            xyz[3 * n + (uint32_t)a] = c;
            xyz[3 * (n + 1) + (uint32_t)a] = v0[a];
        }
        n += 2;
    }
    for (uint32_t k = 0; k < 16; ++k) { /* "lights", far outside */
        for (int a = 0; a < 3; ++a) {
            xyz[3 * n + (uint32_t)a] = (float)(1e4 + 10.0 * k);
        }
        ++n;
    }
    *n_out = n;
    return xyz;
}

static bool same_tree(const bvh_tree *a, const bvh_tree *b) {
    return a->root == b->root && a->n_nodes == b->n_nodes &&
           memcmp(a->nodes, b->nodes, sizeof(bvh_node) * a->n_nodes) == 0;
}

/* w = 0 is the SAH objective (accept_collapsed off), bit for bit, in both algorithms. */
static void test_share_zero_is_sah(void) {
    mesh *m = soup_random(3000, 31, 50.0, 3.0);
    uint32_t n_pts;
    float *xyz = points_on_mesh(m, &n_pts, 1);
    bvh_end_points pts = {xyz, NULL, n_pts};
    for (int par = 0; par < 2; ++par) {
        bvh_tree *ta = test_build_tree(m, BVH_BUILDER_MEDIAN),
                 *tb = test_build_tree(m, BVH_BUILDER_MEDIAN);
        bvh_optimize_config c;
        bvh_optimize_config_defaults(&c);
        c.accept_collapsed = false;
        c.seed = 7;
        c.threads = par ? 2 : 0;
        bvh_optimize_result ra, rb;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_optimize(ta, &c, &ra, NULL, &err), &err);
        c.objective = BVH_OBJECTIVE_SAH_EP;
        c.end_points = &pts;
        c.end_point_share = 0.0;
        CHECK_OK(bvh_optimize(tb, &c, &rb, NULL, &err), &err);
        CHECK(ra.moves_kept > 0);
        CHECK(same_tree(ta, tb));
        CHECK_EQ(ra.batches, rb.batches);
        CHECK_DBL_EQ(ra.cost_after, rb.cost_after);
        CHECK_DBL_EQ(rb.measure_before, ra.cost_before);
        CHECK_NEAR(rb.measure_after, ra.cost_after, 1e-12 * ra.cost_after);
        CHECK_DBL_EQ(ra.measure_after, 0.0);
        bvh_destroy(tb);
        bvh_destroy(ta);
    }
    free(xyz);
    mesh_destroy(m);
}

/* The SAH-EP cost of tree t for points pts and share w, from scratch. */
static double ep_cost_of(const bvh_tree *t, const bvh_end_points *pts, double w) {
    bvh__ep_grid g;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh__ep_grid_build(&g, pts, &t->nodes[t->root].box, BVH__EP_MAX_CELLS, &err), &err);
    double root = bvh__node_area(&t->nodes[t->root]);
    bvh__ep_grid_set_share(&g, w, root);
    bvh_cost_params cp;
    bvh_cost_params_defaults(&cp);
    double inner = 0.0, leaf = 0.0;
    for (uint32_t i = 0; i < t->n_nodes; ++i) {
        double mi = bvh__ep_measure(&g, &t->nodes[i].box);
        *(bvh__is_leaf(&t->nodes[i]) ? &leaf : &inner) += mi;
    }
    bvh__ep_grid_free(&g);
    return (cp.ct * inner + cp.ci * leaf) / root;
}

/* A valid tree every batch, a judged cost that never rises, an exact incremental sum
 * (validate_each_batch checks it), and a lower summed measure than the SAH objective
 * reaches from the same start; the same tree for any thread count. */
static void test_optimizes_measure(void) {
    mesh *m = soup_random(4000, 41, 50.0, 3.0);
    uint32_t n_pts;
    float *xyz = points_on_mesh(m, &n_pts, 2);
    float *w = malloc(sizeof(float) * n_pts);
    for (uint32_t i = 0; i < n_pts; ++i) {
        w[i] = (float)(1 + i % 3);
    }
    for (int weighted = 0; weighted < 2; ++weighted) {
        bvh_end_points pts = {xyz, weighted ? w : NULL, n_pts};
        bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP),
                 *ts = test_build_tree(m, BVH_BUILDER_SWEEP);
        const double start = ep_cost_of(t, &pts, 0.5);
        bvh_optimize_config c;
        bvh_optimize_config_defaults(&c);
        c.validate_each_batch = true;
        bvh_collapse_config cc;
        bvh_collapse_config_defaults(&cc);
        c.track_collapsed = &cc; /* reported only; accept_collapsed is ignored */
        bo_error err;
        bo_error_clear(&err);
        bvh_optimize_result rs;
        CHECK_OK(bvh_optimize(ts, &c, &rs, NULL, &err), &err);
        c.objective = BVH_OBJECTIVE_SAH_EP;
        c.end_points = &pts;
        c.end_point_share = 0.5;
        bvh_trace *tr = NULL;
        CHECK_OK(bvh_trace_create(&tr, &err), &err);
        bvh_optimize_result r;
        CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        CHECK_EQ(r.stop_reason, BVH_STOP_CONVERGED);
        CHECK_NEAR(r.measure_before, start, 1e-12 * start);
        CHECK_NEAR(r.measure_after, ep_cost_of(t, &pts, 0.5), 1e-12 * start);
        CHECK_DBL_LT(r.measure_after, r.measure_before);
        CHECK_DBL_EQ(r.cost_after, bvh_cost_sah(t, NULL));
        const bvh_trace_point *p = bvh_trace_points(tr);
        for (uint32_t i = 1; i < bvh_trace_count(tr); ++i) {
            CHECK_DBL_LE(p[i].cost, p[i - 1].cost * (1.0 + 1e-12));
            CHECK(!isnan(p[i].collapsed_cost) || i > 8);
        }
        /* The last tree is returned: the trace's last cost is its measure. */
        CHECK_NEAR(p[bvh_trace_count(tr) - 1].cost, r.measure_after, 1e-9 * start);
        /* What the objective is for: the SAH tree scores worse on it. */
        CHECK_DBL_LT(r.measure_after, ep_cost_of(ts, &pts, 0.5));
        /* Parallel: the same tree on 1 and 2 threads. */
        bvh_tree *p1 = test_build_tree(m, BVH_BUILDER_SWEEP),
                 *p2 = test_build_tree(m, BVH_BUILDER_SWEEP);
        c.validate_each_batch = false;
        c.track_collapsed = NULL;
        c.parallel = true;
        c.threads = 1;
        bvh_optimize_result r1, r2;
        CHECK_OK(bvh_optimize(p1, &c, &r1, NULL, &err), &err);
        c.threads = 2;
        CHECK_OK(bvh_optimize(p2, &c, &r2, NULL, &err), &err);
        CHECK(same_tree(p1, p2));
        CHECK_OK(bvh_validate_mesh(p2, m, &err), &err);
        CHECK_DBL_LT(r2.measure_after, r2.measure_before);
        bvh_destroy(p2);
        bvh_destroy(p1);
        bvh_trace_destroy(tr);
        bvh_destroy(ts);
        bvh_destroy(t);
    }
    free(w);
    free(xyz);
    mesh_destroy(m);
}

static void test_config_errors(void) {
    mesh *m = soup_random(200, 51, 10.0, 1.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    CHECK_EQ(c.objective, BVH_OBJECTIVE_SAH);
    CHECK(c.end_points == NULL);
    CHECK(c.end_point_share >= 0.0 && c.end_point_share <= 1.0);
    c.objective = BVH_OBJECTIVE_SAH_EP;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "end point");
    float xyz[6] = {1, 2, 3, 4, NAN, 6};
    float wt[2] = {1.0f, -1.0f};
    bvh_end_points none = {xyz, NULL, 0};
    c.end_points = &none;
    bo_error_clear(&err);
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, &err), BO_ERR_INVALID_ARG);
    bvh_end_points bad = {xyz, NULL, 2};
    c.end_points = &bad;
    bo_error_clear(&err);
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "end point 1 is not finite");
    xyz[4] = 5;
    bvh_end_points neg = {xyz, wt, 2};
    c.end_points = &neg;
    bo_error_clear(&err);
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "end point 1 has weight -1");
    wt[1] = 2.0f;
    c.end_point_share = 1.5;
    bo_error_clear(&err);
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "share");
    c.end_point_share = 1.0;
    bo_error_clear(&err);
    CHECK_OK(bvh_optimize(t, &c, NULL, NULL, &err), &err);
    c.objective = (bvh_objective)7;
    CHECK_EQ(bvh_optimize(t, &c, NULL, NULL, NULL), BO_ERR_INVALID_ARG);
    bvh_objective o = BVH_OBJECTIVE_SAH;
    CHECK(bvh_objective_parse("sah-ep", &o));
    CHECK_EQ(o, BVH_OBJECTIVE_SAH_EP);
    CHECK(bvh_objective_parse("sah", &o));
    CHECK_EQ(o, BVH_OBJECTIVE_SAH);
    CHECK(!bvh_objective_parse("epo", &o));
    CHECK(!bvh_objective_parse(NULL, &o));
    CHECK_STR_EQ(bvh_objective_name(BVH_OBJECTIVE_SAH_EP), "sah-ep");
    CHECK_STR_EQ(bvh_objective_name(BVH_OBJECTIVE_SAH), "sah");
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Runs SAH-EP to its own end (no batch limit) on m with the given points, and checks
 * that it stops by a rule, on a valid tree, without NaN and without raising the cost. */
static void run_to_end(const char *what, mesh *m, const float *xyz, uint32_t n_pts) {
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_SWEEP);
    bvh_end_points pts = {xyz, NULL, n_pts};
    const double shares[] = {0.5, 1.0};
    for (size_t k = 0; k < 2; ++k) {
        bvh_optimize_config c;
        bvh_optimize_config_defaults(&c);
        c.validate_each_batch = true;
        c.objective = BVH_OBJECTIVE_SAH_EP;
        c.end_points = &pts;
        c.end_point_share = shares[k];
        bvh_optimize_result r;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(bvh_optimize(t, &c, &r, NULL, &err), &err);
        CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
        if (r.stop_reason != BVH_STOP_CONVERGED && r.stop_reason != BVH_STOP_NOTHING_TO_DO) {
            fprintf(stderr, "%s: stopped by %s\n", what, bvh_stop_reason_name(r.stop_reason));
            CHECK(false);
        }
        CHECK(!isnan(r.measure_after) && !isnan(r.cost_after));
        CHECK_DBL_LE(r.measure_after, r.measure_before);
    }
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_degenerate_inputs(void) {
    uint32_t n;
    /* All points coincident, on a random soup. */
    float same[3 * 500];
    for (int i = 0; i < 500; ++i) {
        same[3 * i] = 20.0f, same[3 * i + 1] = 20.0f, same[3 * i + 2] = 20.0f;
    }
    run_to_end("coincident points", soup_random(1500, 61, 40.0, 2.0), same, 500);
    /* One point. */
    run_to_end("one point", soup_random(1500, 62, 40.0, 2.0), same, 1);
    /* Flat points (z = 0) on a flat grid. */
    mesh *grid = soup_grid(30, 0.5, 0.0);
    float *flat = points_on_mesh(grid, &n, 3);
    for (uint32_t i = 0; i < n; ++i) {
        flat[3 * i + 2] = 0.0f;
    }
    run_to_end("flat", grid, flat, n);
    free(flat);
    /* Huge and tiny scales. */
    const double scales[] = {1e30, 1e-30};
    for (int k = 0; k < 2; ++k) {
        mesh *sm = soup_scaled(2000, 63 + (uint64_t)k, scales[k]);
        float *sp = points_on_mesh(sm, &n, 4);
        for (uint32_t i = n - 16; i < n; ++i) { /* the lights, at the scale too */
            for (int a = 0; a < 3; ++a) {
                sp[3 * i + (uint32_t)a] = (float)(scales[k] * (double)(i % 5));
            }
        }
        run_to_end(k ? "1e-30" : "1e30", sm, sp, n);
        free(sp);
    }
    /* Zero-area triangles (collinear corners) mixed with ordinary ones, and only them. */
    for (int only = 0; only < 2; ++only) {
        const uint32_t nt = 1200;
        float *pos = malloc(sizeof(float) * 9 * nt);
        uint32_t *idx = malloc(sizeof(uint32_t) * 3 * nt);
        uint64_t s = 70 + (uint64_t)only;
        for (uint32_t t = 0; t < nt; ++t) {
            double c[3];
            for (int a = 0; a < 3; ++a) {
                c[a] = bo_test_rand01(&s) * 30;
            }
            for (int v = 0; v < 3; ++v) {
                for (int a = 0; a < 3; ++a) {
                    double off =
                        (only || t % 2) ? (a == 0 ? 0.5 * v : 0.0) : (bo_test_rand01(&s) - 0.5);
                    pos[9 * t + 3 * (uint32_t)v + (uint32_t)a] = (float)(c[a] + off);
                }
                idx[3 * t + (uint32_t)v] = 3 * t + (uint32_t)v;
            }
        }
        mesh *zm = NULL;
        CHECK_OK(mesh_create(pos, 3 * nt, idx, nt, &zm, NULL), (bo_error *)NULL);
        float *zp = points_on_mesh(zm, &n, 5);
        run_to_end(only ? "zero-area only" : "zero-area mixed", zm, zp, n);
        free(zp);
        free(idx);
        free(pos);
    }
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_grid_count_exact_on_cells),
                                         BO_TEST(test_grid_count_conservative),
                                         BO_TEST(test_measure_monotone),
                                         BO_TEST(test_search_matches_exhaustive),
                                         BO_TEST(test_share_zero_is_sah),
                                         BO_TEST(test_optimizes_measure),
                                         BO_TEST(test_config_errors),
                                         BO_TEST(test_degenerate_inputs)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
