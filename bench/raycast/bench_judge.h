/* The benchmark's rays as a ray sample (core/ray_sample.h): the bench's own camera and
 * light in a scene, a sample of every stride-th pixel made from the start tree, and the
 * optimizer's checkpoint hook that prices every checkpoint on it.
 *
 * Objectives (--objective):
 *   sah     the optimizer as it is (moves judged by the collapsed SAH);
 *   sah-ep  BVH_OBJECTIVE_SAH_EP with the sample's ray end points;
 *   rays    SAH moves; the tree kept is the checkpoint (batch 0, the start tree,
 *           included) whose sampled cost `total` is lowest (ties: the later one).
 * Every checkpoint is priced as the bench traces it: a copy, SAH-collapsed with the
 * bench's collapse config. After the run, the "tree used" is whichever of the start and
 * the optimized tree (both collapsed) the sample prices lower (ties: optimized). */
#ifndef BENCH_JUDGE_H
#define BENCH_JUDGE_H

#include "core/aabb.h"
#include "core/bvh.h"
#include "core/collapse.h"
#include "core/mesh.h"
#include "core/optimize.h"
#include "core/ray_sample.h"
#include "core/raycast.h"
#include "core/status.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

typedef enum bench_objective {
    BENCH_OBJECTIVE_SAH,
    BENCH_OBJECTIVE_SAH_EP,
    BENCH_OBJECTIVE_RAYS,
} bench_objective;

/* "sah", "sah-ep", "rays"; parse returns false for an unknown name. */
const char *bench_objective_name(bench_objective o);
bool bench_objective_parse(const char *name, bench_objective *out);

/* One priced checkpoint. */
typedef struct bench_checkpoint {
    uint32_t batch;
    double seconds;                /* the optimizer's time (checkpoints left out) */
    double sah_collapsed;          /* SAH of the collapsed copy */
    double primary, shadow, total; /* ray_sample_cost */
} bench_checkpoint;

typedef struct bench_judge bench_judge;

/* Makes the sample of the bench's rays (bench_rays.h; image w x h, every stride-th
 * pixel) from `start` (a tree over m), traced on n_threads. Borrows m and cc (the
 * collapse config checkpoints are priced with) for the judge's lifetime. */
bo_status bench_judge_create(const mesh *m, const bvh_tree *start, bench_objective objective,
                             uint32_t w, uint32_t h, uint32_t stride, uint32_t n_threads,
                             const bvh_collapse_config *cc, bench_judge **out /* out */,
                             bo_error *err);
/* NULL-safe. */
void bench_judge_destroy(bench_judge *j);

/* Sets the objective, its end points and the checkpoint hook in oc. */
void bench_judge_attach(bench_judge *j, bvh_optimize_config *oc);

/* The first error a checkpoint met (it then stopped the run), or BO_OK. */
bo_status bench_judge_checkpoint_status(const bench_judge *j, const bo_error **err);

/* RAYS: hands over the cheapest checkpoint (collapsed; the caller destroys it), NULL
 * when there is none or for the other objectives. */
bvh_tree *bench_judge_take_best(bench_judge *j, uint32_t *batch /* out */);

/* Prices a tree (collapsed or not) on the sample. */
bo_status bench_judge_price(const bench_judge *j, const bvh_tree *tree,
                            ray_sample_cost *out /* out */, bo_error *err);

/* The sampled pixels' count, and for the check against the bench's own hits: ref holds
 * the bench's primary hits (bench_primary_rays order); counts those at the sampled
 * pixels that hit, and whose shadow rays the bench traces (hits, the light farther than
 * 2e-3). */
void bench_judge_count_ref(const bench_judge *j, const ray *primary, const ray_hit *ref,
                           const float light[3], uint32_t *hits /* out */,
                           uint32_t *shadow /* out */);

const ray_sample *bench_judge_sample(const bench_judge *j);
double bench_judge_sample_seconds(const bench_judge *j);
double bench_judge_checkpoint_seconds(const bench_judge *j);
const bench_checkpoint *bench_judge_checkpoints(const bench_judge *j, uint32_t *n /* out */);

/* What bench_judge_print_json reports besides the judge's own records. */
typedef struct bench_judge_report {
    double sah_start, sah_opt; /* collapsed */
    ray_sample_cost start, opt;
    uint32_t ref_hits, ref_shadow; /* bench_judge_count_ref */
    bool have_kept;                /* RAYS: the optimized tree is checkpoint kept_batch */
    uint32_t kept_batch;
    const bvh_optimize_result *res; /* NULL when the optimizer did not run */
    const bvh_trace *trace;         /* NULL likewise */
} bench_judge_report;

/* Prints the keys objective, sample, start_tree, optimized_tree, tree_used,
 * kept_checkpoint, optimizer, checkpoint_seconds, checkpoints and trace, each line
 * starting with a space and ending with ",\n" (the middle of raycast_bench's object). */
void bench_judge_print_json(FILE *f, const bench_judge *j, const bench_judge_report *r);

#endif
