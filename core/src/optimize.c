/* bvh_optimize: the batch loop of the insertion optimizer and its stop rules. */
#include "collapse_internal.h"
#include "optimize_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The incremental area sum is re-summed from scratch this often, so rounding in the
 * running sum cannot drift into the stop decisions. */
#define RESYNC_BATCHES 16u
/* The time limit is also checked inside a batch, every this many moves. */
#define TIME_CHECK_MOVES 64u

void bvh_optimize_config_defaults(bvh_optimize_config *cfg) {
    memset(cfg, 0, sizeof *cfg);
    cfg->select = BVH_SELECT_COMBINED;
    cfg->batch_fraction = 0.01;
    cfg->min_batch = 8;
    cfg->random_after = 5;
    cfg->converge_batches = 20;
    cfg->converge_rel = 1e-5;
    cfg->target_cost = 0.0;
    cfg->time_limit = 0.0;
    cfg->max_batches = 0;
    cfg->seed = 1;
    bvh_cost_params_defaults(&cfg->cost);
    cfg->accept_collapsed = true;
    cfg->skip_settled = true;
    cfg->random_below = 0.003;
}

static const char *const measure_names[] = {"combined", "area", "random"};

const char *bvh_select_measure_name(bvh_select_measure m) {
    return (unsigned)m <= BVH_SELECT_RANDOM ? measure_names[m] : "unknown";
}

bool bvh_select_measure_parse(const char *name, bvh_select_measure *out) {
    for (unsigned i = 0; i <= BVH_SELECT_RANDOM; ++i) {
        if (name && strcmp(name, measure_names[i]) == 0) {
            *out = (bvh_select_measure)i;
            return true;
        }
    }
    return false;
}

static const char *const stop_names[] = {"converged",   "target_cost", "time_limit",
                                         "batch_limit", "cancelled",   "nothing_to_do"};

const char *bvh_stop_reason_name(bvh_stop_reason r) {
    return (unsigned)r <= BVH_STOP_NOTHING_TO_DO ? stop_names[r] : "unknown";
}

static double default_clock(void *user) {
    (void)user;
    struct timespec ts;
    if (timespec_get(&ts, TIME_UTC) != TIME_UTC) {
        return 0.0;
    }
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct opt_state {
    bvh_tree *tree;
    const bvh_optimize_config *cfg;
    bvh__mover mover;
    bvh__selector sel;
    uint32_t *batch;
    double leaf_area_sum, root_area, inner_sum;
    double t0;
    double paused; /* seconds spent on diagnostics, left out of optimizer_time() */
    bvh_collapse_scratch *collapse;
    /* With track_collapsed: the tree with the lowest collapsed cost seen. The
     * one-primitive-per-leaf cost keeps falling while the collapsed one can creep back
     * up (seen on conference), so the best collapsed tree is the one returned. */
    bvh_node *best_nodes;
    uint32_t best_root;
    double best_collapsed;
    /* With accept_collapsed: the collapse plan kept per node, which moves are judged by
     * (s->mover.cc points here then). The collapsed cost never rises, so it is exact
     * after every batch and the last tree is the best one. */
    bvh__collapsed_costs ccost;
    double *settled;      /* the mover's settled marks (skip_settled), else NULL */
    bvh__dirty_set dirty; /* nodes whose kept selection measure is out of date */
    bvh__par *par;        /* the batch-parallel mode's threads, else NULL */
} opt_state;

static double cost_of(const opt_state *s) {
    return (s->cfg->cost.ct * s->inner_sum + s->cfg->cost.ci * s->leaf_area_sum) /
           s->root_area;
}

/* Wall-clock seconds since the start: what the time limit applies to. */
static double elapsed(const opt_state *s) {
    return s->cfg->clock(s->cfg->clock_user) - s->t0;
}

/* Seconds spent optimizing, without the collapsed-cost diagnostic: the time axis of the
 * trace, so that cost-over-time curves show the optimizer alone. */
static double optimizer_time(const opt_state *s) {
    return elapsed(s) - s->paused;
}

/* The collapsed-cost diagnostic costs about as much as a batch, so after the first
 * batches (where the cost falls fastest) it is taken every TRACK_STRIDE batches: about
 * a fifth of the time. The schedule counts batches, not seconds, because the tree kept
 * is the best one sampled and runs must not depend on timing. */
#define TRACK_ALWAYS_FIRST 8u
#define TRACK_STRIDE 5u

/* The collapsed cost for the trace after `batch`, or NaN when this batch is not
 * sampled. */
static double collapsed_now(opt_state *s, uint32_t batch, bool force) {
    if (!s->collapse) {
        return 0.0;
    }
    if (s->mover.cc) {
        double c = bvh__ccost_value(s->mover.cc, s->tree);
        s->best_collapsed = c < s->best_collapsed ? c : s->best_collapsed;
        return c;
    }
    if (!force && batch > TRACK_ALWAYS_FIRST && batch % TRACK_STRIDE != 0) {
        return NAN;
    }
    double t = s->cfg->clock(s->cfg->clock_user);
    double c = bvh__collapse_cost(s->tree, s->cfg->track_collapsed, s->collapse);
    if (c < s->best_collapsed) {
        s->best_collapsed = c;
        s->best_root = s->tree->root;
        memcpy(s->best_nodes, s->tree->nodes, sizeof(bvh_node) * s->tree->n_nodes);
    }
    s->paused += s->cfg->clock(s->cfg->clock_user) - t;
    return c;
}

/* Puts back the tree with the best collapsed cost, if the last one is worse. */
static void restore_best_collapsed(opt_state *s, double last_collapsed) {
    if (s->collapse && !s->mover.cc && s->best_collapsed < last_collapsed) {
        memcpy(s->tree->nodes, s->best_nodes, sizeof(bvh_node) * s->tree->n_nodes);
        s->tree->root = s->best_root;
    }
}

static bo_status check_config(const bvh_tree *tree, const bvh_optimize_config *cfg,
                              bo_error *err) {
    if (!(cfg->batch_fraction > 0.0 && cfg->batch_fraction <= 1.0)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "batch fraction %g is outside (0, 1]",
                            cfg->batch_fraction);
    }
    if (!(cfg->cost.ct > 0.0) || !(cfg->cost.ci > 0.0) || !isfinite(cfg->cost.ct) ||
        !isfinite(cfg->cost.ci)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "cost constants must be positive");
    }
    if ((unsigned)cfg->select > BVH_SELECT_RANDOM) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown selection measure %d",
                            (int)cfg->select);
    }
    if (cfg->threads > 64) {
        return bo_error_set(err, BO_ERR_LIMIT, "optimizer: %u threads (at most 64)", cfg->threads);
    }
    if (isnan(cfg->time_limit) || isnan(cfg->target_cost) || !(cfg->converge_rel >= 0.0) ||
        !(cfg->random_below >= 0.0)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "NaN or negative limit in the optimizer config");
    }
    for (uint32_t i = 0; i < tree->n_nodes; ++i) {
        if (tree->nodes[i].n_prims > 1) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "the optimizer needs one primitive per leaf; node %u holds %u "
                                "(optimize before collapsing)",
                                i, tree->nodes[i].n_prims);
        }
    }
    return BO_OK;
}

static bo_status record(bvh_trace *trace, uint32_t batch, double seconds, double cost,
                        double best, uint32_t moved, double collapsed, bo_error *err) {
    if (!trace) {
        return BO_OK;
    }
    bvh_trace_point p = {batch, seconds, cost, best, moved, collapsed};
    return bvh_trace_append(trace, &p, err);
}

/* Scratch and sums for a run; on failure the caller still calls state_free. */
static bo_status state_init(opt_state *s, bvh_tree *tree, const bvh_optimize_config *cfg,
                            bo_error *err) {
    memset(s, 0, sizeof *s);
    s->tree = tree;
    s->cfg = cfg;
    s->t0 = cfg->clock(cfg->clock_user);
    const uint32_t nn = tree->n_nodes;
    bo_status mover_st = bvh__mover_init(&s->mover, nn);
    s->sel.measure = malloc(sizeof(double) * ((size_t)nn + 1));
    s->sel.cand = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    s->sel.cap = nn + 1;
    s->batch = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    /* The kept selection measures, settled marks and random draws: see the selector. */
    s->dirty.ids = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    s->dirty.mark = calloc((size_t)nn + 1, sizeof(uint32_t));
    s->sel.node_measure = malloc(sizeof(double) * ((size_t)nn + 1));
    s->sel.pick_mark = calloc((size_t)nn + 1, sizeof(uint32_t));
    s->sel.above = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    s->sel.in_above = calloc((size_t)nn + 1, 1);
    if (cfg->skip_settled) {
        s->settled = malloc(sizeof(double) * ((size_t)nn + 1));
    }
    if (mover_st != BO_OK || !s->sel.measure || !s->sel.cand || !s->batch || !s->dirty.ids ||
        !s->dirty.mark || !s->sel.node_measure || !s->sel.pick_mark || !s->sel.above ||
        !s->sel.in_above || (cfg->skip_settled && !s->settled)) {
        return bo_error_set(err, BO_ERR_NOMEM,
                            "cannot allocate the optimizer's scratch for %u nodes", nn);
    }
    s->dirty.stamp = 1;
    s->dirty.all = true;
    s->sel.dirty = &s->dirty;
    if (s->settled) {
        for (uint32_t i = 0; i <= nn; ++i) {
            s->settled[i] = -1.0;
        }
        s->mover.settled = s->settled;
        s->sel.settled = s->settled;
    }
    if (cfg->track_collapsed) {
        if (cfg->track_collapsed->max_leaf_size < 1) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "maximum leaf size must be at least 1");
        }
        bo_status st = bvh__collapse_scratch_create(nn, &s->collapse, err);
        if (st != BO_OK) {
            return st;
        }
        s->best_collapsed = INFINITY;
        s->best_nodes = malloc(sizeof(bvh_node) * ((size_t)nn + 1));
        if (!s->best_nodes) {
            return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the best-tree snapshot");
        }
    }
    /* Both sums in one pass, each in bvh__inner_area_sum's order. The areas are kept
     * for the collapse plan and the first selection, in the selector's measure array,
     * which the first selection fills only after reading them. */
    double *area = s->sel.measure;
    for (uint32_t i = 0; i < nn; ++i) {
        double a = bvh__node_area(&tree->nodes[i]);
        area[i] = a;
        if (bvh__is_leaf(&tree->nodes[i])) {
            s->leaf_area_sum += a;
        } else {
            s->inner_sum += a;
        }
    }
    s->sel.node_area = area;
    s->root_area = bvh__node_area(&tree->nodes[tree->root]);
    if (cfg->track_collapsed && cfg->accept_collapsed && s->root_area > 0.0 &&
        tree->n_prims >= 4) {
        bo_status st = bvh__ccost_init(&s->ccost, tree, cfg->track_collapsed, area, err);
        if (st != BO_OK) {
            return st;
        }
        s->mover.cc = &s->ccost;
    }
    if (cfg->parallel || cfg->threads >= 2) {
        return bvh__par_create(tree, cfg->threads, &s->par, err);
    }
    return BO_OK;
}

static void state_free(opt_state *s) {
    bvh__par_destroy(s->par);
    bvh__ccost_free(&s->ccost);
    free(s->best_nodes);
    bvh__collapse_scratch_destroy(s->collapse);
    bvh__mover_free(&s->mover);
    free(s->batch);
    free(s->sel.in_above);
    free(s->sel.above);
    free(s->sel.pick_mark);
    free(s->sel.node_measure);
    free(s->dirty.mark);
    free(s->dirty.ids);
    free(s->settled);
    free(s->sel.cand);
    free(s->sel.measure);
}

/* Where a run stands between batches. */
typedef struct run_progress {
    double cost;           /* current */
    double best;           /* lowest seen */
    double best_for_stall; /* last cost that counted as a new best */
    double collapsed;      /* collapsed cost after the last batch (NaN if not sampled) */
    double last_collapsed; /* the last sampled one */
    uint32_t since_best;
    double prev_judged; /* the judged cost after the previous batch */
    double max_drop;    /* the largest drop of it in one batch */
    uint32_t batch;
    bvh_select_measure mode;
    uint64_t rng;
} run_progress;

/* The stop rules checked before a batch; true (and the reason set) to stop. */
static bool stop_before_batch(const opt_state *s, const run_progress *p,
                              bvh_optimize_result *res) {
    const bvh_optimize_config *cfg = s->cfg;
    if (cfg->target_cost > 0.0 &&
        (s->collapse ? p->last_collapsed : p->cost) <= cfg->target_cost) {
        res->stop_reason = BVH_STOP_TARGET_COST;
        return true;
    }
    if (cfg->max_batches && p->batch >= cfg->max_batches) {
        res->stop_reason = BVH_STOP_BATCH_LIMIT;
        return true;
    }
    if (cfg->time_limit > 0.0 && elapsed(s) >= cfg->time_limit) {
        res->stop_reason = BVH_STOP_TIME_LIMIT;
        return true;
    }
    return false;
}

/* The parallel mode's check between moves: the time limit. */
static bool time_is_up(void *user) {
    const opt_state *s = user;
    return elapsed(s) >= s->cfg->time_limit;
}

/* One batch of moves on s->batch[0, n_sel). Returns false when the time limit struck
 * inside it (the moves done so far stand). */
static bool run_moves(opt_state *s, uint32_t n_sel, uint32_t *moved, bvh_optimize_result *res) {
    const bvh_optimize_config *cfg = s->cfg;
    *moved = 0;
    if (s->par) {
        bvh__batch_stats bs = {0, 0, 0, 0.0};
        bool go_on = bvh__par_run_batch(s->par, s->tree, &s->mover, s->batch, n_sel,
                                        cfg->time_limit > 0.0 ? time_is_up : NULL, s, &bs);
        res->moves_tried += bs.tried;
        res->moves_redone += bs.redone;
        s->inner_sum += bs.delta;
        *moved = bs.kept;
        if (!go_on) {
            res->stop_reason = BVH_STOP_TIME_LIMIT;
        }
        return go_on;
    }
    for (uint32_t i = 0; i < n_sel; ++i) {
        if (cfg->time_limit > 0.0 && i % TIME_CHECK_MOVES == TIME_CHECK_MOVES - 1 &&
            elapsed(s) >= cfg->time_limit) {
            res->stop_reason = BVH_STOP_TIME_LIMIT;
            return false;
        }
        bool applied, kept;
        double d = bvh__move_node(s->tree, &s->mover, s->batch[i], &applied, &kept);
        res->moves_tried += applied;
        if (kept) {
            s->inner_sum += d;
            ++*moved;
        }
    }
    return true;
}

/* The test-build check after a batch: a valid tree, up-to-date kept selection measures,
 * an exact running sum and, when moves are judged by it, a kept collapsed cost equal to
 * one computed from scratch. */
static bo_status validate_batch(const opt_state *s, uint32_t batch, bvh_select_measure mode,
                                bo_error *err) {
    bo_status st = bvh_validate(s->tree, err);
    uint32_t bad = 0;
    if (st == BO_OK && !bvh__select_check_kept(s->tree, &s->sel, mode, &bad)) {
        st = bo_error_set(err, BO_ERR_INTERNAL, "kept selection measure of node %u is stale "
                          "after batch %u", bad, batch);
    }
    double exact = bvh__inner_area_sum(s->tree);
    if (st == BO_OK && !(fabs(exact - s->inner_sum) <= 1e-9 * exact)) {
        st = bo_error_set(err, BO_ERR_INTERNAL, "incremental area sum %.17g differs from the "
                          "recomputed %.17g after batch %u", s->inner_sum, exact, batch);
    }
    if (st == BO_OK && s->mover.cc) {
        double kept = bvh__ccost_value(s->mover.cc, s->tree);
        double fresh = bvh__collapse_cost(s->tree, s->cfg->track_collapsed, s->collapse);
        if (kept != fresh) {
            st = bo_error_set(err, BO_ERR_INTERNAL, "kept collapsed cost %.17g differs from "
                              "the recomputed %.17g after batch %u", kept, fresh, batch);
        }
    }
    return st;
}

/* Convergence bookkeeping after a batch on `judged`, the cost the moves are judged by;
 * true (and the reason set) to stop. */
static bool update_stall(const bvh_optimize_config *cfg, run_progress *p, double judged,
                         bvh_optimize_result *res) {
    if (judged < p->best_for_stall * (1.0 - cfg->converge_rel)) {
        p->best_for_stall = judged;
        p->since_best = 0;
    } else {
        ++p->since_best;
    }
    double drop = p->prev_judged - judged;
    p->prev_judged = judged;
    p->max_drop = drop > p->max_drop ? drop : p->max_drop;
    /* A measure-based batch that gains less than random_below of the largest batch gain
     * so far: the measure's best moves are spent (it would go on, but greedily: it
     * leads to worse final costs than random picks from here). */
    bool spent = cfg->random_below > 0.0 && p->batch > 1 && drop < cfg->random_below * p->max_drop;
    if (cfg->random_after && p->mode != BVH_SELECT_RANDOM &&
        (p->since_best >= cfg->random_after || spent)) {
        /* The measure has reached its fixed point; random picks find what it cannot.
         * The stall count restarts so convergence is judged afresh. */
        p->mode = BVH_SELECT_RANDOM;
        p->since_best = 0;
        res->switched_to_random = true;
        res->switch_batch = p->batch;
        return false;
    }
    if (cfg->converge_batches && p->since_best >= cfg->converge_batches) {
        res->stop_reason = BVH_STOP_CONVERGED;
        return true;
    }
    return false;
}

/* Batches until a stop rule fires. */
static bo_status run_batches(opt_state *s, run_progress *p, bvh_optimize_result *res,
                             bvh_trace *trace, bo_error *err) {
    const bvh_optimize_config *cfg = s->cfg;
    const uint32_t n_inner = (s->tree->n_nodes - 1) / 2;
    double k_real = ceil(cfg->batch_fraction * (double)n_inner);
    uint32_t k = k_real > (double)UINT32_MAX ? UINT32_MAX : (uint32_t)k_real;
    k = k < cfg->min_batch ? cfg->min_batch : k;
    /* The target is judged on the collapsed cost when it is tracked, so then that cost
     * is needed after every batch. */
    const bool track_every_batch = cfg->target_cost > 0.0;
    bool stopped = false;
    while (!stopped && !stop_before_batch(s, p, res)) {
        uint32_t n_sel = bvh__select_batch(s->tree, &s->sel, p->mode, k, &p->rng, s->batch);
        /* Only a measure-based selection reads the dirty set. */
        s->mover.dirty = s->sel.dirty && p->mode != BVH_SELECT_RANDOM ? s->sel.dirty : NULL;
        if (n_sel == 0) {
            res->stop_reason = BVH_STOP_NOTHING_TO_DO;
            break;
        }
        uint32_t moved;
        stopped = !run_moves(s, n_sel, &moved, res);
        res->moves_kept += moved;
        ++p->batch;
        if (p->batch % RESYNC_BATCHES == 0) {
            s->inner_sum = bvh__inner_area_sum(s->tree);
        }
        if (cfg->validate_each_batch) {
            bo_status st = validate_batch(s, p->batch, p->mode, err);
            if (st != BO_OK) {
                return st;
            }
        }
        p->cost = cost_of(s);
        p->best = p->cost < p->best ? p->cost : p->best;
        p->collapsed = collapsed_now(s, p->batch, track_every_batch);
        if (!isnan(p->collapsed)) {
            p->last_collapsed = p->collapsed;
        }
        double seconds = optimizer_time(s);
        bo_status st = record(trace, p->batch, seconds, p->cost, p->best, moved, p->collapsed, err);
        if (st != BO_OK) {
            return st;
        }
        stopped |= update_stall(cfg, p, s->mover.cc ? p->collapsed : p->cost, res);
        if (cfg->progress && !cfg->progress(cfg->progress_user, p->batch, seconds, p->cost)) {
            res->stop_reason = BVH_STOP_CANCELLED;
            stopped = true;
        }
    }
    return BO_OK;
}

bo_status bvh_optimize(bvh_tree *tree, const bvh_optimize_config *cfg_in,
                       bvh_optimize_result *result, bvh_trace *trace, bo_error *err) {
    bvh_optimize_config cfg;
    if (cfg_in) {
        cfg = *cfg_in;
    } else {
        bvh_optimize_config_defaults(&cfg);
    }
    if (!cfg.clock) {
        cfg.clock = default_clock;
    }
    bvh_optimize_result res_local;
    bvh_optimize_result *res = result ? result : &res_local;
    memset(res, 0, sizeof *res);
    res->parallel = cfg.parallel || cfg.threads >= 2;
    res->threads = res->parallel && cfg.threads > 1 ? cfg.threads : 1;
    bo_status st = check_config(tree, &cfg, err);
    if (st != BO_OK) {
        return st;
    }
    opt_state s;
    st = state_init(&s, tree, &cfg, err);
    if (st != BO_OK) {
        goto done;
    }
    if (!(s.root_area > 0.0) || tree->n_prims < 4) {
        res->cost_before = res->cost_after = bvh_cost_sah(tree, &cfg.cost);
        res->collapsed_before = res->collapsed_after = collapsed_now(&s, 0, true);
        res->stop_reason = BVH_STOP_NOTHING_TO_DO;
        st = record(trace, 0, 0.0, res->cost_before, res->cost_before, 0,
                    res->collapsed_before, err);
        goto done;
    }
    run_progress p;
    memset(&p, 0, sizeof p);
    p.cost = p.best = p.best_for_stall = res->cost_before = cost_of(&s);
    p.collapsed = p.last_collapsed = res->collapsed_before = collapsed_now(&s, 0, true);
    if (s.mover.cc) {
        p.best_for_stall = p.collapsed;
    }
    p.prev_judged = p.best_for_stall;
    p.mode = cfg.select;
    p.rng = cfg.seed;
    st = record(trace, 0, 0.0, p.cost, p.cost, 0, p.collapsed, err);
    if (st == BO_OK) {
        st = run_batches(&s, &p, res, trace, err);
    }
    if (st != BO_OK) {
        goto done;
    }
    res->batches = p.batch;
    res->seconds = optimizer_time(&s);
    if (s.collapse) {
        /* The final tree is always costed, so the best-tree choice sees it. */
        double final_collapsed =
            isnan(p.collapsed) ? collapsed_now(&s, p.batch, true) : p.collapsed;
        restore_best_collapsed(&s, final_collapsed);
        res->collapsed_after =
            s.best_collapsed < final_collapsed ? s.best_collapsed : final_collapsed;
    }
    res->cost_after = bvh_cost_sah(tree, &cfg.cost);
    res->wall_seconds = elapsed(&s);
done:
    if (res->seconds == 0.0) {
        res->seconds = optimizer_time(&s);
        res->wall_seconds = elapsed(&s);
    }
    state_free(&s);
    return st;
}
