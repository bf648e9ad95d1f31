/* The job pipeline's state, shared by its phases (job_pipeline.c) and its report
 * (job_report.c). Private to the jobs module. */
#ifndef JOBS_JOB_PIPELINE_INTERNAL_H
#define JOBS_JOB_PIPELINE_INTERNAL_H

#include "build_run.h"
#include "compare.h"
#include "compare_explain.h"
#include "core/render.h"
#include "jobs/job_pipeline.h"
#include "optimize_run.h"
#include "ray_judge.h"

#include <jansson.h>

typedef enum pipe_phase_id {
    PHASE_PARSING,
    PHASE_BUILDING,
    PHASE_OPTIMIZING,
    PHASE_COLLAPSING,
    PHASE_RENDERING,
    PHASE_ENCODING,
    PHASE_REFERENCE,
    PHASE_COMPARING,
    PHASE_REPORTING,
    PHASE_COUNT
} pipe_phase_id;

typedef enum pipe_phase_state { PHASE_PENDING, PHASE_RUN, PHASE_SKIPPED } pipe_phase_state;

typedef struct pipe_phase {
    pipe_phase_state state;
    double seconds;
    char reason[200]; /* why it was skipped, or a note on how it ran */
} pipe_phase;

typedef struct pipe_state {
    const job_pipeline_input *in;
    const job_spec *spec;
    const job_pipeline_hooks *hooks;
    job_pipeline_result *res;
    double t_start;
    double deadline; /* t_start + wall_seconds; 0 = none */
    bool canceled, timed_out;
    bool scene_fault; /* the parse failed on the scene text (job__scene_error_is_scene_fault) */
    const char *phase_now; /* the phase running, for the timeout message */

    char scene_path[JOB_PIPELINE_PATH_SIZE]; /* the .pov the job renders */
    char input_sha256[65];                   /* of the input file as given */
    job__build_spec bspec;
    job__build_result build;
    job__optimize_run opt;
    scene *s;
    uint32_t n_shadow_lights;
    bvh_stats stats_before;
    double cost_before_leaf_policy; /* the built tree in the spec's leaf policy */
    double cost_before_one_per_leaf;
    double best_sample;   /* lowest cost seen by the sample hook */
    double last_progress; /* when the phase hook was last called from the optimizer */

    /* The job's own rays judge the trees (ray_judge.h): the sample, the built tree kept
     * (in the leaf policy) when optimizing, both trees' prices, and which was traced. */
    job__ray_judge *judge;
    bvh_tree *initial;
    double sah_initial;
    ray_sample_cost ray_initial, ray_optimized;
    bool priced_optimized;
    bool used_initial;
    bool kept_checkpoint; /* objective rays: an earlier checkpoint became the tree */

    render_config rc;
    render_stats rstats;
    float *img;
    job__compare_result cmp;
    job__explain ex; /* the differing pixels explained (compare_explain.h) */
    pipe_phase phases[PHASE_COUNT];
} pipe_state;

/* "parsing", "building", ... */
const char *job__pipe_phase_name(pipe_phase_id id);

/* The report object (see job_pipeline.h); NULL when out of memory. */
json_t *job__pipe_report(const pipe_state *ps);
/* The convergence series: {"ct", "ci", "leaf_policy", "points": [[t, batch, cost,
 * best_cost, collapsed_cost|null], ...]} decimated to at most max_points. */
json_t *job__pipe_convergence(const pipe_state *ps, uint32_t max_points);

#endif
