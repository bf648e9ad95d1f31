/* The optimize stage of the job pipeline (build_run.h): bvh_optimize on the freshly
 * built tree, with the collapsed cost tracked when the spec collapses afterwards, then
 * bvh_validate_mesh. Shared by `bvhopt optimize` and `bvhopt main`. Private to the jobs
 * module. */
#ifndef JOBS_OPTIMIZE_RUN_H
#define JOBS_OPTIMIZE_RUN_H

#include "build_run.h"
#include "core/optimize.h"

/* Stage order: job__build_import, job__build_tree, job__optimize_tree,
 * job__build_collapse, job__optimize_measure. */
typedef struct job__optimize_run {
    /* The caller's settings: select, batch, stop rules, seed. The stage overrides cost
     * (with the spec's) and track_collapsed (the spec's collapse when it collapses). */
    bvh_optimize_config cfg;
    bvh_optimize_result result;
    bvh_trace *trace;    /* owned: every batch, and batch 0 */
    double wall_seconds; /* bvh_optimize as a whole, collapsed-cost tracking included */
    /* The SAH cost in the spec's leaf policy: with collapse, the collapsed costs of the
     * freshly built tree (result.collapsed_before) and of the final collapsed tree;
     * else the one-triangle-per-leaf costs before and after optimizing. */
    double sah_cost_before;
    double sah_cost_after;
    /* Set by the caller when the progress callback stopped the run because the user
     * asked to (Ctrl-C in bvhopt): a cancel then reports as "interrupted". Core has no
     * such reason; it only knows that its callback said stop (BVH_STOP_CANCELLED). */
    bool interrupted;
} job__optimize_run;

/* cfg = bvh_optimize_config_defaults, the rest zero. */
void job__optimize_run_init(job__optimize_run *run);
/* Frees the trace and zeroes run. NULL-safe. */
void job__optimize_run_release(job__optimize_run *run);

/* Optimizes res->tree in place with run->cfg (cost = spec->cost; track_collapsed = the
 * spec's collapse cap and costs when spec->collapse, so the best collapsed tree is the
 * one kept), records the trace, and validates the result (failure: BO_ERR_INTERNAL). */
bo_status job__optimize_tree(const job__build_spec *spec, job__build_result *res,
                             job__optimize_run *run, bo_error *err);

/* After job__build_collapse: job__build_measure, and run->sah_cost_after from it. */
void job__optimize_measure(const job__build_spec *spec, job__build_result *res,
                           job__optimize_run *run);

/* The stop reason's name for reports: bvh_stop_reason_name, except "interrupted" for a
 * BVH_STOP_CANCELLED run with run->interrupted set. */
const char *job__optimize_stop_name(const job__optimize_run *run);

/* 100 * (before - after) / before for the spec's leaf policy; 0 when before is 0. */
double job__optimize_reduction_pct(const job__optimize_run *run);

#endif
