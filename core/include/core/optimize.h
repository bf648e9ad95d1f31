/* Insertion-based BVH optimization (Bittner, Hapala, Havran 2013).
 *
 * Repeatedly selects a batch of inefficient inner nodes, takes each out together with
 * its parent, and reinserts its two children (the larger one first) where a
 * branch-and-bound search from the root finds the least growth of the tree's summed
 * inner-node area. A move that would raise the cost is undone, so the cost never
 * rises (with track_collapsed and accept_collapsed the cost judged is the collapsed
 * one, and the one-per-leaf cost may rise a little). Works on trees with one primitive
 * per leaf (as the builders make them); run bvh_collapse afterwards.
 *
 * The cost the optimizer tracks is the SAH cost of the tree as it stands (one
 * primitive per leaf), with the configured constants; with BVH_OBJECTIVE_SAH_EP it is
 * that cost with the end-point measure m in place of the area ratio (bvh_objective). */
#ifndef CORE_OPTIMIZE_H
#define CORE_OPTIMIZE_H

#include <stdbool.h>
#include <stdint.h>

#include "core/bvh.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum bvh_select_measure {
    BVH_SELECT_COMBINED, /* M_sum * M_min * M_area */
    BVH_SELECT_AREA,     /* SA(N) */
    BVH_SELECT_RANDOM,   /* uniformly random inner nodes */
} bvh_select_measure;

/* What the moves minimise. SAH: the summed inner-node area (rays from far away).
 * SAH_EP: the SAH with the measure of a box blended with the share of the job's ray end
 * points inside it, after the end-point overlap of Aila, Karras and Laine (HPG 2013):
 *   m(B) = (1 - w) * SA(B) / SA(root) + w * E(B) / E_total,
 * E(B) the summed weight of the end points in B (counted on a grid, rounded outwards so
 * that m grows with the box: the search's bounds need that), E_total that of the points
 * in the root's box (points outside every box, such as lights away from the geometry,
 * would only scale w down, so they are left out). Rays that start or end on surfaces
 * (shadow rays, primary rays) visit the boxes around their end points whatever their
 * area; the SAH does not see them. */
typedef enum bvh_objective {
    BVH_OBJECTIVE_SAH,    /* today's behaviour, bit for bit */
    BVH_OBJECTIVE_SAH_EP, /* needs end_points */
} bvh_objective;

/* The job's ray end points (hit points, light positions), borrowed for the call. */
typedef struct bvh_end_points {
    const float *xyz;    /* 3 floats a point; finite */
    const float *weight; /* n weights, finite and >= 0 (kept to 20 bits relative to the
                            largest); NULL = 1 each */
    uint32_t n;
} bvh_end_points;

typedef enum bvh_stop_reason {
    BVH_STOP_CONVERGED,    /* no new best cost for converge_batches batches */
    BVH_STOP_TARGET_COST,  /* cost <= target_cost (the collapsed cost when tracked) */
    BVH_STOP_TIME_LIMIT,   /* time_limit seconds elapsed */
    BVH_STOP_BATCH_LIMIT,  /* max_batches batches done */
    BVH_STOP_CANCELLED,    /* the progress callback returned false */
    BVH_STOP_NOTHING_TO_DO /* the tree has no movable node (fewer than 4 primitives, or
                              a zero-area root) */
} bvh_stop_reason;

/* Called after every batch with the elapsed seconds and the current cost; returning
 * false stops the optimizer (stop reason BVH_STOP_CANCELLED, status BO_OK: the tree is
 * valid and no worse than the input). */
typedef bool (*bvh_progress_fn)(void *user, uint32_t batch, double seconds, double cost);

/* A monotonic clock in seconds; lets tests drive the time limit deterministically. */
typedef double (*bvh_clock_fn)(void *user);

/* A checkpoint of the run: called with the tree as it stands (valid, one primitive per
 * leaf; read it, do not keep it) to measure it in a way the optimizer does not know, e.g.
 * the cost of a sample of a job's own rays. It writes two numbers into value (NaN for
 * none), which the trace point of that batch keeps as ray_cost_primary and
 * ray_cost_shadow. Returning false stops the run (BVH_STOP_CANCELLED). Its time is left
 * out of the trace's seconds (it counts against time_limit). */
typedef bool (*bvh_checkpoint_fn)(void *user, const bvh_tree *tree, uint32_t batch, double seconds,
                                  double value[2]);

typedef struct bvh_optimize_config {
    bvh_select_measure select;
    double batch_fraction;       /* share of the inner nodes per batch, (0, 1]; 0.01 */
    uint32_t min_batch;          /* at least this many per batch; 8 */
    uint32_t random_after;       /* switch to random selection after this many batches
                                    without a new best cost; 0 = never; 5 */
    uint32_t converge_batches;   /* stop after this many batches without a new best cost
                                    (counted from the selection switch); 0 = off; 20 */
    double converge_rel;         /* a "new best" must beat the old by this share; 1e-5 */
    double target_cost;          /* stop at or below this cost; <= 0 = off */
    double time_limit;           /* wall-clock seconds, diagnostics included; <= 0 = off */
    uint32_t max_batches;        /* 0 = off */
    uint64_t seed;               /* random selection and tie order; 1 */
    bvh_cost_params cost;        /* C_T, C_I */
    bvh_progress_fn progress;    /* NULL = none */
    void *progress_user;
    bvh_clock_fn clock;          /* NULL = the C11 clock (timespec_get) */
    void *clock_user;
    bool validate_each_batch;    /* run bvh_validate after every batch (tests) */
    /* When set, trace points also hold the cost the tree would have after bvh_collapse
     * with this config, the optimizer returns the tree whose collapsed cost was lowest,
     * and target_cost is compared with the collapsed cost (the one users see after the
     * leaf collapse). With accept_collapsed (the default) it is kept up to date by
     * every move and so known after every batch. Without it, computing it costs about a
     * batch, so after the first 8 batches it is taken every 5th batch (every batch when
     * a target cost is set), a schedule of batch counts so that runs stay deterministic;
     * unsampled points hold NaN, and its time counts against time_limit but not in the
     * trace's seconds. Borrowed for the call. */
    const bvh_collapse_config *track_collapsed;
    /* With track_collapsed: judge every move by the collapsed cost instead of the summed
     * inner-node area. A move is kept when it lowers the collapsed cost, or leaves it
     * equal without raising the area sum; others are undone. The collapse plan is then
     * kept per node along the paths a move changes, so the collapsed cost is exact after
     * every batch (no sampling: every trace point holds it), it never rises, the last
     * tree is the best one, and random_after / converge_batches count batches without a
     * new best collapsed cost. Without track_collapsed it has no effect. true */
    bool accept_collapsed;
    /* The measure-based selection (combined, area) passes over "settled" nodes: those
     * whose last move changed nothing (undone, or put back where they were) and whose
     * box has not changed since. Without it the measure picks the same immovable top
     * nodes batch after batch until random selection takes over; with it, it works
     * down the ranking (sibenik from the sweep start: 90% of the run's drop after 19
     * batches instead of 96). When every candidate is settled, all are ranked again.
     * Random selection ignores it. true */
    bool skip_settled;
    /* Also switch to random selection (when random_after is on) after a measure-based
     * batch whose drop of the judged cost is below this share of the largest one-batch
     * drop so far; 0 = off. 0.003 (sibenik, sweep start, seeds 1-4: 113.40 on
     * average; 0.01: 113.47; off: the measure phase runs on to worse final costs, e.g.
     * conference 78.50 instead of 78.43) */
    double random_below;
    /* The batch-parallel algorithm: each batch's reinsertion searches run on `threads`
     * threads against the tree as it was at the batch's start; then one thread applies
     * the moves in the batch's order, each to the place its search found unless an
     * earlier move of the batch changed a node the search read (its root path, its
     * children and sibling, or the root paths of the places found), in which case it is
     * searched again on the tree as it then stands (in parallel in a second and third
     * round, sequentially after that). Worse moves are undone as always. The
     * result depends on the seed, never on the thread count (threads 1 gives the same
     * tree as threads 8), but differs from the sequential algorithm's. Used when
     * `parallel` is set or threads >= 2; otherwise (the default: false, 0) the
     * sequential algorithm runs, unchanged. */
    bool parallel;
    uint32_t threads; /* 0 or 1: one thread; at most 64 */
    /* Checkpoints (NULL = none): before the first batch, after batches 1, 2, 3, 4, 6,
     * 8, 16, 32, ... (a schedule of batch counts, so that runs do not depend on timing,
     * about log-spaced in time as batches take about equal time: 10 on a run of 64
     * batches, 13 on 512), and on the tree returned, after the last batch (its trace
     * point is the last one). */
    bvh_checkpoint_fn checkpoint;
    void *checkpoint_user;
    /* The objective (see bvh_objective). With SAH_EP, m takes the area's place in the
     * reinsertion search, the move acceptance and the node selection; moves are judged
     * by the summed inner-node measure (accept_collapsed is ignored; track_collapsed
     * still samples the SAH collapsed cost for the trace, but the tree returned is the
     * last one, whose summed measure is the lowest: moves never raise it); the trace's
     * cost, the progress callback and target_cost are on the SAH-EP cost (result's
     * measure_*). BVH_OBJECTIVE_SAH */
    bvh_objective objective;
    /* Needed (n >= 1) for SAH_EP, else BO_ERR_INVALID_ARG; borrowed for the call. */
    const bvh_end_points *end_points;
    /* w of m(B), in [0, 1]. 0.1 */
    double end_point_share;
} bvh_optimize_config;

void bvh_optimize_config_defaults(bvh_optimize_config *cfg);

/* "sah", "sah-ep"; parse returns false for an unknown name. */
const char *bvh_objective_name(bvh_objective o);
bool bvh_objective_parse(const char *name, bvh_objective *out);

/* "combined", "area", "random"; parse returns false for an unknown name. */
const char *bvh_select_measure_name(bvh_select_measure m);
bool bvh_select_measure_parse(const char *name, bvh_select_measure *out);
/* "converged", "target_cost", "time_limit", "batch_limit", "cancelled", "nothing_to_do" */
const char *bvh_stop_reason_name(bvh_stop_reason r);

/* One point of the optimizer's run: the "error against run time" series. */
typedef struct bvh_trace_point {
    uint32_t batch;       /* 0 = before the first batch */
    double seconds;       /* optimizing time since the start (diagnostics left out) */
    double cost;          /* after this batch */
    double best_cost;     /* lowest so far; moves never raise the cost, so this equals
                             cost up to the rounding of the periodic re-summation
                             (unless accept_collapsed judges moves by the collapsed
                             cost instead) */
    uint32_t nodes_moved; /* moves kept in this batch */
    double collapsed_cost; /* cost after a leaf collapse: 0 unless track_collapsed, NaN
                              where it was not sampled */
    /* The checkpoint's two values (bvh_checkpoint_fn); NaN at other batches. */
    double ray_cost_primary;
    double ray_cost_shadow;
} bvh_trace_point;

/* A growing list of trace points, owned by the caller. */
typedef struct bvh_trace bvh_trace;

bo_status bvh_trace_create(bvh_trace **out, bo_error *err);
void bvh_trace_destroy(bvh_trace *trace);
uint32_t bvh_trace_count(const bvh_trace *trace);
/* Borrowed array of bvh_trace_count points; valid until the trace changes. */
const bvh_trace_point *bvh_trace_points(const bvh_trace *trace);
/* Appends a point (used by the optimizer; exposed for tests and tools). */
bo_status bvh_trace_append(bvh_trace *trace, const bvh_trace_point *p, bo_error *err);
/* Picks at most max_points of the trace's points into out (capacity max_points):
 * the first and the last, the checkpoints (points with a ray cost; as many as fit, the
 * earliest first), and the points where the cost changed most in between, in order.
 * Returns the number written. max_points >= 2. */
uint32_t bvh_trace_decimate(const bvh_trace *trace, uint32_t max_points, bvh_trace_point *out);

typedef struct bvh_optimize_result {
    double cost_before;
    double cost_after;
    double collapsed_before; /* with track_collapsed; else 0 */
    double collapsed_after;
    uint32_t batches;
    double seconds;      /* optimizing time, diagnostics left out */
    double wall_seconds; /* the whole call */
    bvh_stop_reason stop_reason;
    uint64_t moves_tried;
    uint64_t moves_kept;
    bool switched_to_random; /* random_after took effect */
    uint32_t switch_batch;   /* the batch after which it did */
    bool parallel;           /* the batch-parallel algorithm ran */
    uint32_t threads;        /* threads it used (1 for the sequential one) */
    uint64_t moves_redone;   /* parallel: searches done again after a conflict */
    /* SAH_EP: the SAH-EP cost, C_T * (sum of m over inner nodes) + C_I * (sum of m over
     * leaves), before and after (the SAH's formula with m in place of SA / SA(root));
     * 0 for the SAH objective or when there was nothing to do. */
    double measure_before;
    double measure_after;
} bvh_optimize_result;

/* Optimizes tree in place. cfg NULL means defaults; result and trace may be NULL.
 * Fails with BO_ERR_INVALID_ARG for a tree with multi-primitive leaves or a bad
 * config; with BO_ERR_INTERNAL if validate_each_batch finds a broken tree. */
bo_status bvh_optimize(bvh_tree *tree, const bvh_optimize_config *cfg,
                       bvh_optimize_result *result, bvh_trace *trace, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
