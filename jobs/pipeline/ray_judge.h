/* The job's own rays judge its trees (core/ray_sample.h): a fixed sample of the render's
 * rays, made once from the built tree, prices the initial tree, every optimizer
 * checkpoint and the optimized tree in the job's leaf policy, so that reports give the
 * rays' cost next to the SAH and the renderer traces the tree the rays find cheaper.
 * Shared by `bvhopt render` and the job pipeline. Private to the jobs module. */
#ifndef JOBS_RAY_JUDGE_H
#define JOBS_RAY_JUDGE_H

#include "core/optimize.h"
#include "core/ray_sample.h"
#include "jobs/job_spec.h"

#include <jansson.h>
#include <stdbool.h>

typedef struct job__ray_judge_spec {
    uint32_t width, height; /* the render's image */
    uint32_t stride;        /* sampled pixels: every stride-th in x and y; 8 */
    uint32_t n_threads;
    bvh_cost_params cost;
    bool collapse; /* trees are priced after an SAH collapse to at most max_leaf */
    uint32_t max_leaf;
    job_objective objective;
} job__ray_judge_spec;

typedef struct job__ray_judge job__ray_judge;

/* Makes the sample from `tree` (over world, scene_flatten of s; any valid tree). The
 * judge borrows s and world for its lifetime. */
bo_status job__ray_judge_create(const scene *s, const mesh *world, const bvh_tree *tree,
                                const job__ray_judge_spec *spec, job__ray_judge **out,
                                bo_error *err);
void job__ray_judge_destroy(job__ray_judge *j);

/* Sets cfg's checkpoint hook (every checkpoint priced, its primary and shadow cost into
 * the trace) and, for SAH_EP, the objective and the sample's end points (none when every
 * sampled ray misses: the SAH's objective then). */
void job__ray_judge_attach(job__ray_judge *j, bvh_optimize_config *cfg);

/* After bvh_optimize with the hook attached: the first checkpoint failure (BO_OK when
 * none; a failing checkpoint stops the run). */
bo_status job__ray_judge_checkpoint_status(const job__ray_judge *j, bo_error *err);

/* RAYS: when a checkpoint before the last priced lower than the tree the optimizer
 * returned, replaces *tree (one primitive per leaf, as the optimizer's) with it and
 * returns true. Otherwise false, *tree untouched. */
bool job__ray_judge_take_best(job__ray_judge *j, bvh_tree **tree);

/* After an optimizer run with the hook attached (and job__ray_judge_take_best): the
 * price of the start (the first checkpoint: the built tree in the leaf policy) and of
 * the tree kept (the last checkpoint, or the one take_best kept), which the same
 * collapse would give again. BO_ERR_INTERNAL when no checkpoint ran. */
bo_status job__ray_judge_prices(const job__ray_judge *j, ray_sample_cost *start,
                                ray_sample_cost *kept, bo_error *err);

/* The sample itself and the cost constants it prices with (for job__render_price). */
const ray_sample *job__ray_judge_sample(const job__ray_judge *j);
const bvh_cost_params *job__ray_judge_cost(const job__ray_judge *j);

/* Seconds spent making the sample (its camera rays traced for their hits). */
double job__ray_judge_sample_seconds(const job__ray_judge *j);

/* {"stride", "primary_rays", "hits", "shadow_rays", "seconds" (making the sample),
 * "checkpoints", "checkpoint_seconds", "objective", "best_checkpoint_batch"|null}. */
json_t *job__ray_judge_json(const job__ray_judge *j);

/* {"primary", "shadow", "total", "primary_nodes", ..., "shadow_rays"}. */
json_t *job__ray_cost_json(const ray_sample_cost *c);

#endif
