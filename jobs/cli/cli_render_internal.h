/* `bvhopt render`'s pieces, shared by its files: the options, the outcome of a run, and
 * the progress line (cli_render_progress.c) and the report and summary
 * (cli_render_report.c) that read them; cli_render.c parses and runs. Private to the
 * jobs module. */
#ifndef JOBS_CLI_RENDER_INTERNAL_H
#define JOBS_CLI_RENDER_INTERNAL_H

#include "build_run.h"
#include "cli_internal.h"
#include "cli_progress.h"
#include "compare.h"
#include "compare_explain.h"
#include "core/bvh_file.h"
#include "core/render.h"
#include "optimize_run.h"
#include "ray_judge.h"
#include "render_run.h"

#include <stdbool.h>
#include <stdint.h>

typedef struct render_options {
    job__build_spec spec;
    job__cli_build_flags flags;
    bvh_optimize_config opt_cfg;
    bool optimize;
    bool builder_given;     /* --builder: else binned when not optimizing, sweep when optimizing */
    const char *trace_path; /* accepted for symmetry with optimize; unused */
    const char *out_path;
    const char *reference; /* NULL, "povray" or an image path */
    const char *report_path;
    const char *bvh_path;   /* --bvh: render with this stored tree instead of building */
    bvh_file_meta bvh_meta; /* --bvh: the file's header (builder, leaf policy) */
    bool inspect;           /* --inspect X,Y */
    uint32_t inspect_x, inspect_y;
    render_config rc;
    job_objective objective; /* --objective; default JOB_OBJECTIVE_DEFAULT */
    uint32_t sample_stride;  /* --sample-stride; 8 */
    uint32_t render_repeat;  /* --render-repeat: renders of each tree; the median time. 0
                                (default): 3 when optimizing, else 1 */
} render_options;

/* The progress line (cli_progress.h) through the phases; during the renders, the
 * renderer's cancel hook redraws it and stops the render on Ctrl-C. */
typedef struct render_progress {
    job__cli_progress line;
    job__cli_optimize_progress opt; /* the optimizer's line */
    const char *phase;
    uint32_t renders_total, renders_done; /* of the render_repeat renders of each tree */
    double render_start, render_seconds;  /* the current render's start; the finished
                                             renders' time */
} render_progress;

/* Ranks the trees the sample prices and traces the cheaper one: the job's own rays. */
#define JOB_OBJECTIVE_DEFAULT JOB_OBJECTIVE_RAYS

typedef struct render_outcome {
    scene *s;
    job__build_result res;
    job__optimize_run run;
    bvh_tree *initial; /* the unoptimized tree, when optimizing (in the leaf policy) */
    float *img, *img_initial;
    render_stats stats, stats_initial;
    /* Median trace seconds of the render_repeat renders of each tree. */
    double render_median, render_median_initial;
    job__ray_judge *judge;
    ray_sample_cost ray_cost, ray_cost_initial;
    double sah_initial;   /* the initial tree's SAH cost in the leaf policy */
    bool used_initial;    /* the initial tree priced lower: its image is the output */
    bool took_checkpoint; /* objective rays: an earlier checkpoint was kept */
    bool identical;
    double parse_seconds, write_seconds, reference_seconds, compare_seconds;
    bool compared;
    job__compare_result cmp;
    job__explain ex;
    render_pixel_probe probe; /* --inspect */
    char ref_path[4200];
    char diff_path[4200];
    char png_path[4200];
    render_progress *progress;
} render_outcome;

/* Draws the progress line at once: the phase, or the render under way with its time
 * left. */
void job__cli_render_progress_draw(render_progress *rp);

/* A new phase: drawn at once. Then a Ctrl-C that came meanwhile stops the run here
 * (BO_ERR_CANCELLED "interrupted before PHASE"). */
bo_status job__cli_render_enter_phase(render_progress *rp, const char *phase, bo_error *err);

/* render_config.cancel (user: the render_progress): asked after each block of the
 * calling thread; redraws the line when due, true once Ctrl-C came. */
bool job__cli_render_cancel(void *user);

/* --report: the JSON report of a finished run, written atomically to o->report_path. */
bo_status job__cli_render_write_report(const render_options *o, const render_outcome *out,
                                       bo_error *err);

/* The text summary on stdout of a finished run. */
void job__cli_render_print_summary(const job_cli_io *io, const render_options *o,
                                   const render_outcome *out);

#endif
