/* bvh_optimize: the batch loop of the insertion optimizer and its stop rules. */
#include "collapse_internal.h"
#include "optimize_endpoints_internal.h"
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
    cfg->objective = BVH_OBJECTIVE_SAH;
    cfg->end_points = NULL;
    /* The best share of those tried (0.02 to 0.4) on horse, sibenik and crytek_sponza
     * with camera hit points and a light: larger shares trade more primary-ray work for
     * less shadow-ray work than they gain. */
    cfg->end_point_share = 0.1;
}

static const char *const objective_names[] = {"sah", "sah-ep"};

const char *bvh_objective_name(bvh_objective o) {
    return (unsigned)o <= BVH_OBJECTIVE_SAH_EP ? objective_names[o] : "unknown";
}

bool bvh_objective_parse(const char *name, bvh_objective *out) {
    for (unsigned i = 0; i <= BVH_OBJECTIVE_SAH_EP; ++i) {
        if (name && strcmp(name, objective_names[i]) == 0) {
            *out = (bvh_objective)i;
            return true;
        }
    }
    return false;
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
    /* SAH_EP: the end-point grid, and ep pointing at it (NULL: the SAH objective). The
     * sums above (inner_sum, leaf_area_sum) then hold m' instead of areas, so cost_of
     * is the SAH-EP cost; root_area stays SA(root). */
    bvh__ep_grid ep_grid;
    const bvh__ep_grid *ep;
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
        return (double)NAN;
    }
    double t = s->cfg->clock(s->cfg->clock_user);
    double c = bvh__collapse_cost(s->tree, s->cfg->track_collapsed, s->collapse);
    /* SAH_EP returns the last tree (the lowest summed measure): the collapsed cost is
     * only reported, so no best tree is kept (and none is put back). */
    if (!s->ep && c < s->best_collapsed) {
        s->best_collapsed = c;
        s->best_root = s->tree->root;
        memcpy(s->best_nodes, s->tree->nodes, sizeof(bvh_node) * s->tree->n_nodes);
    }
    s->paused += s->cfg->clock(s->cfg->clock_user) - t;
    return c;
}

/* Puts back the tree with the best collapsed cost, if the last one is worse; true if
 * it did. */
static bool restore_best_collapsed(opt_state *s, double last_collapsed) {
    if (s->collapse && !s->mover.cc && s->best_collapsed < last_collapsed) {
        memcpy(s->tree->nodes, s->best_nodes, sizeof(bvh_node) * s->tree->n_nodes);
        s->tree->root = s->best_root;
        return true;
    }
    return false;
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
    if ((unsigned)cfg->objective > BVH_OBJECTIVE_SAH_EP) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown objective %d", (int)cfg->objective);
    }
    if (cfg->objective == BVH_OBJECTIVE_SAH_EP) {
        if (!cfg->end_points || cfg->end_points->n == 0 || !cfg->end_points->xyz) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "the sah-ep objective needs at least one ray end point");
        }
        if (!(cfg->end_point_share >= 0.0 && cfg->end_point_share <= 1.0)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "end-point share %g is outside [0, 1]",
                                cfg->end_point_share);
        }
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

static bo_status record(bvh_trace *trace, uint32_t batch, double seconds, double cost, double best,
                        uint32_t moved, double collapsed, const double ray[2], bo_error *err) {
    if (!trace) {
        return BO_OK;
    }
    bvh_trace_point p = {batch, seconds, cost, best, moved, collapsed, ray[0], ray[1]};
    return bvh_trace_append(trace, &p, err);
}

/* Batches 0, 1, 2, 3, 4, 6, then the powers of two: about log-spaced in time (batches
 * take about equal time), at least 10 on a run of 100 batches, and few enough that a
 * checkpoint (a collapsed copy priced on a ray sample) stays a small share of the run. */
static bool checkpoint_due(uint32_t batch) {
    return batch <= 4u || batch == 6u || (batch & (batch - 1u)) == 0u;
}

/* Runs the checkpoint hook on the tree as it stands (when due or forced), its time left
 * out of the trace's seconds. value gets NaN when there is none. Returns false when
 * the hook asked to stop. */
static bool checkpoint_now(opt_state *s, uint32_t batch, bool force, double seconds,
                           double value[2]) {
    value[0] = value[1] = (double)NAN;
    if (!s->cfg->checkpoint || !(force || checkpoint_due(batch))) {
        return true;
    }
    double t = s->cfg->clock(s->cfg->clock_user);
    bool go_on = s->cfg->checkpoint(s->cfg->checkpoint_user, s->tree, batch, seconds, value);
    s->paused += s->cfg->clock(s->cfg->clock_user) - t;
    return go_on;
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
        s->best_collapsed = (double)INFINITY;
        s->best_nodes = malloc(sizeof(bvh_node) * ((size_t)nn + 1));
        if (!s->best_nodes) {
            return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the best-tree snapshot");
        }
    }
    s->root_area = bvh__node_area(&tree->nodes[tree->root]);
    if (cfg->objective == BVH_OBJECTIVE_SAH_EP) {
        /* Every box the run makes lies in the root's, so only points in it can count. */
        bo_status st = bvh__ep_grid_build(&s->ep_grid, cfg->end_points,
                                          &tree->nodes[tree->root].box, BVH__EP_MAX_CELLS, err);
        if (st != BO_OK) {
            return st;
        }
        bvh__ep_grid_set_share(&s->ep_grid, cfg->end_point_share, s->root_area);
        s->ep = &s->ep_grid;
        s->mover.ep = s->ep;
        s->sel.ep = s->ep;
    }
    /* Both sums in one pass, each in bvh__inner_area_sum's order. The areas (m' for
     * SAH_EP) are kept for the collapse plan and the first selection, in the selector's
     * measure array, which the first selection fills only after reading them. */
    double *area = s->sel.measure;
    for (uint32_t i = 0; i < nn; ++i) {
        double a = bvh__objective_measure(s->ep, &tree->nodes[i].box);
        area[i] = a;
        if (bvh__is_leaf(&tree->nodes[i])) {
            s->leaf_area_sum += a;
        } else {
            s->inner_sum += a;
        }
    }
    s->sel.node_area = area;
    /* SAH_EP judges moves by the summed measure alone (accept_collapsed is ignored). */
    if (!s->ep && cfg->track_collapsed && cfg->accept_collapsed && s->root_area > 0.0 &&
        tree->n_prims >= 4) {
        bo_status st = bvh__ccost_init(&s->ccost, tree, cfg->track_collapsed, area, err);
        if (st != BO_OK) {
            return st;
        }
        s->mover.cc = &s->ccost;
    }
    if (cfg->parallel || cfg->threads >= 2) {
        return bvh__par_create(tree, cfg->threads, s->ep, &s->par, err);
    }
    return BO_OK;
}

static void state_free(opt_state *s) {
    bvh__par_destroy(s->par);
    bvh__ep_grid_free(&s->ep_grid);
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
    uint32_t last_checkpoint; /* the last batch the checkpoint hook saw */
} run_progress;

/* The stop rules checked before a batch; true (and the reason set) to stop. */
static bool stop_before_batch(const opt_state *s, const run_progress *p,
                              bvh_optimize_result *res) {
    const bvh_optimize_config *cfg = s->cfg;
    if (cfg->target_cost > 0.0 &&
        (s->collapse && !s->ep ? p->last_collapsed : p->cost) <= cfg->target_cost) {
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
    double exact = bvh__inner_measure_sum(s->tree, s->ep);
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
            s->inner_sum = bvh__inner_measure_sum(s->tree, s->ep);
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
        double ray[2];
        if (!checkpoint_now(s, p->batch, false, seconds, ray)) {
            res->stop_reason = BVH_STOP_CANCELLED;
            stopped = true;
        }
        p->last_checkpoint = isnan(ray[0]) && isnan(ray[1]) ? p->last_checkpoint : p->batch;
        bo_status st =
            record(trace, p->batch, seconds, p->cost, p->best, moved, p->collapsed, ray, err);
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
        double ray[2];
        (void)checkpoint_now(&s, 0, true, 0.0, ray);
        st = record(trace, 0, 0.0, res->cost_before, res->cost_before, 0, res->collapsed_before,
                    ray, err);
        goto done;
    }
    run_progress p;
    memset(&p, 0, sizeof p);
    p.cost = p.best = p.best_for_stall = res->cost_before = cost_of(&s);
    if (s.ep) {
        /* The run goes by the SAH-EP cost; the result also tells the SAH one. */
        res->measure_before = p.cost;
        res->cost_before = bvh_cost_sah(tree, &cfg.cost);
    }
    p.collapsed = p.last_collapsed = res->collapsed_before = collapsed_now(&s, 0, true);
    if (s.mover.cc) {
        p.best_for_stall = p.collapsed;
    }
    p.prev_judged = p.best_for_stall;
    p.mode = cfg.select;
    p.rng = cfg.seed;
    double ray[2];
    bool go_on = checkpoint_now(&s, 0, true, 0.0, ray);
    st = record(trace, 0, 0.0, p.cost, p.cost, 0, p.collapsed, ray, err);
    if (!go_on) {
        res->stop_reason = BVH_STOP_CANCELLED;
    } else if (st == BO_OK) {
        st = run_batches(&s, &p, res, trace, err);
    }
    if (st != BO_OK) {
        goto done;
    }
    res->batches = p.batch;
    res->seconds = optimizer_time(&s);
    bool restored = false;
    if (s.collapse) {
        /* The final tree is always costed, so the best-tree choice sees it. */
        double final_collapsed =
            isnan(p.collapsed) ? collapsed_now(&s, p.batch, true) : p.collapsed;
        restored = restore_best_collapsed(&s, final_collapsed);
        res->collapsed_after =
            s.best_collapsed < final_collapsed ? s.best_collapsed : final_collapsed;
    }
    /* The tree returned gets a checkpoint of its own unless the last batch's was on it;
     * its values go to the last trace point, which then describes the tree returned. */
    if (cfg.checkpoint && (restored || p.last_checkpoint != p.batch)) {
        (void)checkpoint_now(&s, p.batch, true, res->seconds, ray);
        if (trace) {
            bvh__trace_set_last_ray_cost(trace, ray);
        }
    }
    res->cost_after = bvh_cost_sah(tree, &cfg.cost);
    if (s.ep) {
        s.inner_sum = bvh__inner_measure_sum(tree, s.ep);
        res->measure_after = cost_of(&s);
    }
    res->wall_seconds = elapsed(&s);
done:
    if (res->seconds == 0.0) {
        res->seconds = optimizer_time(&s);
        res->wall_seconds = elapsed(&s);
    }
    state_free(&s);
    return st;
}
