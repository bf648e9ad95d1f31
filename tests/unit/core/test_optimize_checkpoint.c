/* The optimizer's checkpoint hook: when it runs, that its values reach the trace, that
 * its time stays out of the trace's seconds, that the tree returned gets one, that it
 * can stop the run, and that decimating a trace keeps the checkpoints. */
#include "check.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "core/optimize.h"
#include "soup.h"
#include "test_tree.h"

#include <math.h>

typedef struct hook_log {
    double now;          /* the fake clock */
    double hook_seconds; /* what one hook call costs on that clock */
    uint32_t calls;
    uint32_t batches[64];
    uint32_t stop_at; /* return false at this call (0 = never) */
    const mesh *m;
} hook_log;

static double fake_clock(void *user) {
    hook_log *h = user;
    h->now += 0.001;
    return h->now;
}

/* value[0] = the tree's SAH cost, value[1] = the call's number: both checkable. */
static bool hook(void *user, const bvh_tree *tree, uint32_t batch, double seconds,
                 double value[2]) {
    (void)seconds;
    hook_log *h = user;
    bvh_cost_params cp;
    bvh_cost_params_defaults(&cp);
    value[0] = bvh_cost_sah(tree, &cp);
    value[1] = (double)h->calls;
    if (h->calls < 64) {
        h->batches[h->calls] = batch;
    }
    ++h->calls;
    h->now += h->hook_seconds;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_validate_mesh(tree, h->m, &err), &err);
    return h->stop_at == 0 || h->calls != h->stop_at;
}

static bool is_pow2_or_zero(uint32_t b) {
    return (b & (b - 1u)) == 0u;
}

/* The schedule optimize.h gives: 0, 1, 2, 3, 4, 6, then the powers of two. */
static bool scheduled(uint32_t b) {
    return b <= 4u || b == 6u || is_pow2_or_zero(b);
}

/* Batches 0, 1, 2, 3, 4, 6, 8, 16, 32 and the last one, values in those trace points only, and
 * an hour of hook time per call invisible in the trace's seconds. */
static void test_schedule_values_and_pause(bool collapse) {
    mesh *m = soup_random(3000, 7, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    hook_log h = {0};
    h.hook_seconds = 3600.0;
    h.m = m;
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    c.max_batches = 37;
    c.converge_batches = 0;
    c.clock = fake_clock;
    c.clock_user = &h;
    c.checkpoint = hook;
    c.checkpoint_user = &h;
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    c.track_collapsed = collapse ? &cc : NULL;
    bvh_trace *tr = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    bvh_optimize_result r;
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_EQ(r.batches, 37);
    /* 0, 1, 2, 3, 4, 6, 8, 16, 32, then the tree returned after batch 37. */
    static const uint32_t want[10] = {0, 1, 2, 3, 4, 6, 8, 16, 32, 37};
    CHECK_EQ(h.calls, 10);
    for (uint32_t i = 0; i < 10; ++i) {
        CHECK_EQ(h.batches[i], want[i]);
    }
    const bvh_trace_point *p = bvh_trace_points(tr);
    uint32_t n = bvh_trace_count(tr);
    CHECK_EQ(n, 38);
    uint32_t seen = 0;
    for (uint32_t i = 0; i < n; ++i) {
        bool due = scheduled(p[i].batch) || i == n - 1;
        CHECK_EQ(!isnan(p[i].ray_cost_primary), due);
        if (due) {
            CHECK_DBL_EQ(p[i].ray_cost_shadow, (double)seen);
            ++seen;
        }
        /* The hook's hours are not optimizing time. */
        CHECK_DBL_LE(p[i].seconds, 10.0);
    }
    CHECK_DBL_LE(r.seconds, 10.0);
    CHECK_DBL_GE(r.wall_seconds, 10 * 3600.0);
    /* The last point describes the tree returned. */
    bvh_cost_params cp;
    bvh_cost_params_defaults(&cp);
    CHECK_NEAR(p[n - 1].ray_cost_primary, bvh_cost_sah(t, &cp), 1e-9);
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_schedule_plain(void) {
    test_schedule_values_and_pause(false);
}

static void test_schedule_collapsed(void) {
    test_schedule_values_and_pause(true);
}

/* A run that stops on a scheduled batch does not checkpoint the same tree twice. */
static void test_last_batch_scheduled(void) {
    mesh *m = soup_random(2000, 9, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    hook_log h = {0};
    h.m = m;
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    c.max_batches = 16;
    c.converge_batches = 0;
    c.checkpoint = hook;
    c.checkpoint_user = &h;
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    c.track_collapsed = &cc; /* accept_collapsed: the last tree is the one returned */
    bo_error err;
    bo_error_clear(&err);
    bvh_optimize_result r;
    CHECK_OK(bvh_optimize(t, &c, &r, NULL, &err), &err);
    CHECK_EQ(r.batches, 16);
    CHECK_EQ(h.calls, 8); /* 0, 1, 2, 3, 4, 6, 8, 16 */
    bvh_destroy(t);
    mesh_destroy(m);
}

/* false from the hook stops the run after that batch, the tree valid. */
static void test_hook_stops(void) {
    mesh *m = soup_random(2000, 11, 50.0, 3.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    hook_log h = {0};
    h.m = m;
    h.stop_at = 6; /* the sixth checkpoint: batch 6 */
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    c.converge_batches = 0;
    c.max_batches = 100;
    c.checkpoint = hook;
    c.checkpoint_user = &h;
    bo_error err;
    bo_error_clear(&err);
    bvh_optimize_result r;
    CHECK_OK(bvh_optimize(t, &c, &r, NULL, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_CANCELLED);
    CHECK_EQ(r.batches, 6);
    CHECK_OK(bvh_validate_mesh(t, m, &err), &err);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Nothing to optimize (3 triangles): the one checkpoint still runs. */
static void test_nothing_to_do(void) {
    mesh *m = soup_random(3, 13, 5.0, 1.0);
    bvh_tree *t = test_build_tree(m, BVH_BUILDER_MEDIAN);
    hook_log h = {0};
    h.m = m;
    bvh_optimize_config c;
    bvh_optimize_config_defaults(&c);
    c.checkpoint = hook;
    c.checkpoint_user = &h;
    bvh_trace *tr = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_trace_create(&tr, &err), &err);
    bvh_optimize_result r;
    CHECK_OK(bvh_optimize(t, &c, &r, tr, &err), &err);
    CHECK_EQ(r.stop_reason, BVH_STOP_NOTHING_TO_DO);
    CHECK_EQ(h.calls, 1);
    CHECK_EQ(bvh_trace_count(tr), 1);
    CHECK(!isnan(bvh_trace_points(tr)[0].ray_cost_primary));
    bvh_trace_destroy(tr);
    bvh_destroy(t);
    mesh_destroy(m);
}

/* Decimating 5001 points to 40 keeps every checkpoint (14 of them) when they fit, the
 * earliest when they do not, and stays within the budget, in order. */
static void test_decimate_keeps_checkpoints(void) {
    bvh_trace *tr = NULL;
    CHECK_OK(bvh_trace_create(&tr, NULL), (bo_error *)NULL);
    uint32_t n_ckpt = 0;
    for (uint32_t i = 0; i <= 5000; ++i) {
        double c = 100.0 + 50.0 * exp(-(double)i / 300.0);
        bool ck = i > 0 && i < 5000 && is_pow2_or_zero(i) && i >= 1;
        n_ckpt += ck;
        bvh_trace_point p = {i, 0.001 * i, c, c, 10, 0.0, ck ? c : (double)NAN, (double)NAN};
        CHECK_OK(bvh_trace_append(tr, &p, NULL), (bo_error *)NULL);
    }
    CHECK_EQ(n_ckpt, 13); /* 1, 2, ..., 4096 */
    const uint32_t budgets[] = {40, 12, 2};
    for (int b = 0; b < 3; ++b) {
        bvh_trace_point out[64];
        uint32_t n = bvh_trace_decimate(tr, budgets[b], out);
        CHECK_LE(n, budgets[b]);
        CHECK_EQ(out[0].batch, 0);
        CHECK_EQ(out[n - 1].batch, 5000);
        uint32_t kept = 0, last_kept = 0;
        for (uint32_t i = 1; i < n; ++i) {
            CHECK_GT(out[i].batch, out[i - 1].batch);
            if (!isnan(out[i].ray_cost_primary)) {
                ++kept;
                last_kept = out[i].batch;
            }
        }
        uint32_t want = n_ckpt < budgets[b] - 2 ? n_ckpt : budgets[b] - 2;
        CHECK_EQ(kept, want);
        if (want > 0) {
            CHECK_EQ(last_kept, 1u << (want - 1)); /* the earliest ones */
        }
    }
    bvh_trace_destroy(tr);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_schedule_plain),       BO_TEST(test_schedule_collapsed),
        BO_TEST(test_last_batch_scheduled), BO_TEST(test_hook_stops),
        BO_TEST(test_nothing_to_do),        BO_TEST(test_decimate_keeps_checkpoints)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
