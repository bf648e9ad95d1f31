/* `bvhopt batch DIR ...`: the nightly regression batch without the daemon. Every *.pov in
 * DIR (sorted by name, not recursive, hidden files skipped) runs through job_pipeline_run
 * with one job_spec, writing its artifacts into OUT/<scene>/; the rows are then judged
 * against a baseline (jobs/batch_eval.h), the Markdown summary goes to stdout, and the
 * requested files (baseline, JSON, Markdown, JUnit) are written atomically. A scene whose
 * pipeline fails is a failed row and the batch goes on. Exit 0 when the verdict is pass or
 * warn, 1 on fail (or bad input: an unreadable DIR or baseline), 2 on a usage error.
 * With --slurm the scenes run as the tasks of one Slurm job array instead
 * (cli_batch_slurm.c), and their rows come back into the same batch and the same outputs. */
#include "cli_batch.h"

#include "cli_internal.h"
#include "cli_interrupt.h"
#include "cli_progress.h"
#include "jobs/batch_eval.h"
#include "jobs/job_pipeline.h"
#include "jobs/job_spec.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CMD "batch"

/* The batch's own defaults, over job_spec_defaults: small images, a short optimizer. */
#define BATCH_WIDTH      320
#define BATCH_HEIGHT     240
#define BATCH_TIME_LIMIT 2.0

/* Command-line options that set a job_spec field, by its query-parameter name. */
static const struct {
    const char *option;
    const char *key;
} spec_options[] = {
    {"--width", "width"},
    {"--height", "height"},
    {"--threads", "threads"},
    {"--builder", "builder"},
    {"--bins", "bins"},
    {"--ct", "ct"},
    {"--ci", "ci"},
    {"--optimize", "optimize"},
    {"--select", "select"},
    {"--batch", "batch"},
    {"--converge", "converge"},
    {"--seed", "seed"},
    {"--collapse", "collapse"},
    {"--max-leaf", "max_leaf"},
    {"--time-limit", "time_limit"},
    {"--max-batches", "max_batches"},
    {"--target-cost", "target_cost"},
    {"--wall-seconds", "wall_seconds"},
    {"--reference", "reference"},
};

/* The parsed command line; shared with the Slurm executor, hence in cli_batch.h. */
typedef job__batch_options batch_options;

/* Parses a threshold option into *dst; -1 when argv[*i] is none, 0 when parsed, else the
 * exit status. */
static int threshold_option(int argc, char **argv, int *i, const job_cli_io *io,
                            job_batch_thresholds *th) {
    const struct {
        const char *option;
        double *dst;
    } opts[] = {
        {"--threshold-cost-fail", &th->cost_fail_pct},
        {"--threshold-cost-warn", &th->cost_warn_pct},
        {"--threshold-mean-error", &th->mean_error_fail},
        {"--threshold-render-warn", &th->render_warn_pct},
        {"--threshold-render-min", &th->render_warn_min_seconds},
    };
    const char *v = NULL;
    for (size_t k = 0; k < sizeof opts / sizeof opts[0]; ++k) {
        if (job__cli_option(argc, argv, i, opts[k].option, &v)) {
            if (!job__cli_parse_non_negative(v, opts[k].dst)) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": %s must be a number >= 0, got '%s'", opts[k].option,
                                     v ? v : "");
            }
            return 0;
        }
    }
    if (job__cli_option(argc, argv, i, "--threshold-comparison", &v)) {
        if (v && strcmp(v, "fail") == 0) {
            th->comparison_fail = true;
        } else if (v && strcmp(v, "ignore") == 0) {
            th->comparison_fail = false;
        } else {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 CMD ": --threshold-comparison must be fail or ignore, got '%s'",
                                 v ? v : "");
        }
        return 0;
    }
    return -1;
}

/* Parses a job setting into o->spec; -1 when argv[*i] is none, 0 when parsed, else the
 * exit status. */
static int spec_option(int argc, char **argv, int *i, const job_cli_io *io, batch_options *o) {
    const char *v = NULL;
    for (size_t k = 0; k < sizeof spec_options / sizeof spec_options[0]; ++k) {
        if (job__cli_option(argc, argv, i, spec_options[k].option, &v)) {
            if (!v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s needs a value",
                                     spec_options[k].option);
            }
            bo_error err;
            bo_error_clear(&err);
            if (job_spec_set(&o->spec, spec_options[k].key, v, &err) != BO_OK) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s: %s", spec_options[k].option,
                                     err.message);
            }
            return 0;
        }
    }
    return -1;
}

/* The file options: -1 when argv[*i] is none, 0 when parsed, else the exit status. */
static int path_option(int argc, char **argv, int *i, const job_cli_io *io, batch_options *o) {
    const struct {
        const char *option;
        const char **dst;
    } opts[] = {
        {"--baseline", &o->baseline_path},
        {"--write-baseline", &o->write_baseline_path},
        {"--out", &o->out_dir},
        {"--json", &o->json_path},
        {"--markdown", &o->markdown_path},
        {"--junit", &o->junit_path},
    };
    const char *v = NULL;
    for (size_t k = 0; k < sizeof opts / sizeof opts[0]; ++k) {
        if (job__cli_option(argc, argv, i, opts[k].option, &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s needs a %s", opts[k].option,
                                     opts[k].dst == &o->out_dir ? "folder" : "file name");
            }
            *opts[k].dst = v;
            return 0;
        }
    }
    return -1;
}

static int parse_batch_options(int argc, char **argv, const job_cli_io *io, batch_options *o) {
    job_spec_defaults(&o->spec);
    o->spec.width = BATCH_WIDTH;
    o->spec.height = BATCH_HEIGHT;
    o->spec.time_limit = BATCH_TIME_LIMIT;
    job_batch_thresholds_defaults(&o->th);
    o->out_dir = "batch-out";
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        int rc = path_option(argc, argv, &i, io, o);
        if (rc < 0) {
            rc = threshold_option(argc, argv, &i, io, &o->th);
        }
        if (rc < 0) {
            rc = spec_option(argc, argv, &i, io, o);
        }
        if (rc < 0) {
            rc = job__cli_library_option(CMD, argc, argv, &i, io, &o->lib);
        }
        if (rc < 0) {
            rc = job__batch_slurm_option(argc, argv, &i, io, &o->slurm);
        }
        if (rc >= 0) {
            if (rc != 0) {
                return rc;
            }
            continue;
        }
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            job__cli_print_usage(io, CMD); /* the full help (cli_help.c) */
            return JOB_CLI_EXIT_OK;
        }
        if (arg[0] == '-' && arg[1] != '\0') {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 CMD ": unknown option '%s' (try 'bvhopt --help')", arg);
        }
        if (o->dir) {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": more than one DIR ('%s', '%s')",
                                 o->dir, arg);
        }
        o->dir = arg;
    }
    if (o->dir == NULL) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": DIR (a folder of .pov scenes) is required");
    }
    bo_error err;
    bo_error_clear(&err);
    if (job_batch_thresholds_check(&o->th, &err) != BO_OK) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s", err.message);
    }
    o->argc = argc;
    o->argv = argv;
    return job__batch_slurm_options_check(io, &o->slurm);
}

static bo_status read_baseline(const char *path, job_batch *out, bo_error *err) {
    char *text = NULL;
    size_t len = 0;
    bo_status st = job__batch_read_file(path, &text, &len, err);
    if (st == BO_OK) {
        st = job_batch_baseline_parse(text, len, path, out, err);
    }
    free(text);
    return st;
}

typedef bo_status (*render_fn)(const job_batch_eval *ev, char **out, bo_error *err);

static bo_status write_outputs(const batch_options *o, const job_batch *batch,
                               const job_batch_eval *ev, bo_error *err) {
    char *text = NULL;
    bo_status st = BO_OK;
    if (o->write_baseline_path) {
        st = job_batch_baseline_json(batch, &text, err);
        st = st == BO_OK
                 ? job__batch_write_text(o->write_baseline_path, "--write-baseline", text, err)
                 : st;
        free(text);
        text = NULL;
    }
    const struct {
        const char *path;
        const char *option;
        render_fn render;
    } files[] = {
        {o->json_path, "--json", job_batch_report_json},
        {o->markdown_path, "--markdown", job_batch_report_markdown},
        {o->junit_path, "--junit", job_batch_report_junit},
    };
    for (size_t k = 0; k < sizeof files / sizeof files[0] && st == BO_OK; ++k) {
        if (files[k].path == NULL) {
            continue;
        }
        st = files[k].render(ev, &text, err);
        st = st == BO_OK ? job__batch_write_text(files[k].path, files[k].option, text, err) : st;
        free(text);
        text = NULL;
    }
    return st;
}

/* The in-process batch's progress line (cli_progress.h): the scene and its phase, the
 * optimizer's cost, and the time left from the share done (the scenes finished and the
 * current one's phase progress, as the pipeline reports it). */
typedef struct batch_progress {
    job__cli_progress line;
    size_t k, n;      /* scene k (0-based) of n */
    const char *name; /* its file name */
    const char *phase;
    double share;      /* of the current scene, 0-1 */
    double cost, best; /* the optimizer's (best: the lowest so far); NaN outside the
                          optimizing phase */
} batch_progress;

static void draw_batch_progress(batch_progress *bp) {
    char elapsed[32], left[32], cost[64] = "";
    double t = job__cli_progress_elapsed(&bp->line);
    double done = ((double)bp->k + bp->share) / (double)bp->n;
    if (!isnan(bp->cost)) {
        /* The pipeline does not tell the cost before the first batch: no reduction. */
        (void)snprintf(cost, sizeof cost, ", cost %.6g", bp->best);
    }
    job__cli_progress_draw(
        &bp->line, CMD ": %zu/%zu %s: %s%s, %s elapsed, %s left%s", bp->k + 1, bp->n, bp->name,
        bp->phase, cost, job__cli_progress_time(t, elapsed, sizeof elapsed),
        job__cli_progress_time(job__cli_progress_eta(t, done), left, sizeof left),
        job__cli_interrupted() ? "; interrupted, stopping" : "");
}

static void on_phase(void *user, const char *phase, double progress) {
    batch_progress *bp = user;
    bool changed = bp->phase == NULL || strcmp(bp->phase, phase) != 0;
    if (changed) {
        bp->cost = bp->best = (double)NAN;
    }
    bp->phase = phase;
    bp->share = progress >= 0.0 && progress <= 1.0 ? progress : bp->share;
    if (job__cli_progress_due(&bp->line)) {
        draw_batch_progress(bp);
    }
}

static void on_sample(void *user, double seconds, uint32_t batch, double cost, double best) {
    (void)seconds;
    (void)batch;
    batch_progress *bp = user;
    bp->cost = cost;
    bp->best = best;
    if (job__cli_progress_due(&bp->line)) {
        draw_batch_progress(bp);
    }
}

/* True when the scene's pipeline stopped because the user asked (its cancel hook said
 * so), not when it finished before the hook was asked again. */
static bool row_cut_short(const job_batch_row *row) {
    return row->failed && strcmp(row->fail_reason, "canceled") == 0;
}

/* The one-line error of a Ctrl-C that stops the batch: which scene it cut short, or
 * between which scenes it came, and how many scenes had finished. */
static bo_status interrupted_error(const job__batch_scenes *scenes, size_t n_finished,
                                   bool cut_short, bo_error *err) {
    const size_t n = scenes->n;
    if (cut_short) {
        return bo_error_set(err, BO_ERR_CANCELLED,
                            "interrupted during scene %zu of %zu (%s), %zu finished before it; "
                            "no summary or report written",
                            n_finished + 1, n, scenes->names[n_finished], n_finished);
    }
    if (n_finished == 0) {
        return bo_error_set(err, BO_ERR_CANCELLED,
                            "interrupted before the first of %zu scenes; no summary or report "
                            "written",
                            n);
    }
    return bo_error_set(err, BO_ERR_CANCELLED,
                        "interrupted after scene %zu of %zu (%s) finished, before scene %zu "
                        "(%s); no summary or report written",
                        n_finished, n, scenes->names[n_finished - 1], n_finished + 1,
                        scenes->names[n_finished]);
}

/* The scenes one after another in this process. Ctrl-C during a scene stops it (its
 * pipeline cancels) and the batch; between scenes it stops the batch before the next
 * one; either way BO_ERR_CANCELLED saying which scenes finished. A Ctrl-C after the last
 * scene finished cut nothing short: the batch is judged and reported as usual. */
static bo_status run_in_process(const batch_options *o, const job__batch_scenes *scenes,
                                job_batch *batch, const job_cli_io *io, bo_error *err) {
    batch_progress bp;
    memset(&bp, 0, sizeof bp);
    job__cli_progress_start(&bp.line, io->err);
    bp.n = scenes->n;
    job_pipeline_hooks hooks = {&bp, on_phase, on_sample, job__cli_interrupt_cancel};
    batch_options with_hooks = *o;
    with_hooks.hooks = &hooks;
    bo_status st = BO_OK;
    size_t n_finished = 0;
    bool cut_short = false, stopped = false;
    for (size_t k = 0; st == BO_OK && k < scenes->n; ++k) {
        if (job__cli_interrupted()) {
            stopped = true; /* before scene k: it never starts */
            break;
        }
        bp.k = k;
        bp.name = scenes->names[k];
        bp.phase = "starting";
        bp.share = 0.0;
        bp.cost = bp.best = (double)NAN;
        draw_batch_progress(&bp);
        job_batch_row row;
        job__batch_run_scene(&with_hooks, scenes->names[k], &row);
        if (row_cut_short(&row) && job__cli_interrupted()) {
            stopped = cut_short = true;
            break;
        }
        st = job_batch_add(batch, &row, err);
        n_finished += st == BO_OK;
    }
    job__cli_progress_finish(&bp.line);
    if (st == BO_OK && stopped) {
        st = interrupted_error(scenes, n_finished, cut_short, err);
    }
    return st;
}

/* A Slurm array task: one scene, its row into a file; no verdicts, no outputs. */
static int run_slurm_task(const batch_options *o, const job_cli_io *io) {
    bo_error err;
    bo_error_clear(&err);
    job__batch_scenes scenes = {NULL, 0, 0};
    bo_status st = job__batch_list_scenes(o->dir, &scenes, &err);
    st = st == BO_OK ? job__batch_slurm_task(o, &scenes, io, &err) : st;
    job__batch_scenes_release(&scenes);
    return st == BO_OK ? JOB_CLI_EXIT_OK : job__cli_fail_error(io, &err);
}

int job__cli_batch(int argc, char **argv, const job_cli_io *io) {
    batch_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_batch_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    if (o.slurm.task) {
        return run_slurm_task(&o, io);
    }
    bo_error err;
    bo_error_clear(&err);
    job_batch baseline, batch;
    job_batch_init(&baseline);
    job_batch_init(&batch);
    job_batch_eval ev;
    memset(&ev, 0, sizeof ev);
    job__batch_scenes scenes = {NULL, 0, 0};
    bo_status st = BO_OK;
    if (o.baseline_path) {
        st = read_baseline(o.baseline_path, &baseline, &err);
    }
    st = st == BO_OK ? job__batch_list_scenes(o.dir, &scenes, &err) : st;
    st = st == BO_OK ? job__batch_make_dirs(o.out_dir, &err) : st;
    if (st == BO_OK && o.slurm.enabled) {
        st = job__batch_slurm_run(&o, &scenes, &batch, &err);
    } else if (st == BO_OK) {
        job__cli_interrupt_install();
        st = run_in_process(&o, &scenes, &batch, io, &err);
        job__cli_interrupt_restore();
        if (st == BO_ERR_CANCELLED && job__cli_interrupted()) {
            rc = job__cli_fail(io, JOB__CLI_EXIT_INTERRUPTED, CMD ": %s", err.message);
            goto done;
        }
    }
    st = st == BO_OK
             ? job_batch_evaluate(&batch, o.baseline_path ? &baseline : NULL, &o.th, &ev, &err)
             : st;
    char *md = NULL;
    st = st == BO_OK ? job_batch_report_markdown(&ev, &md, &err) : st;
    if (st == BO_OK) {
        job__cli_print(io, "%s", md);
        st = write_outputs(&o, &batch, &ev, &err);
    }
    free(md);
    if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else {
        rc = ev.overall == JOB_BATCH_FAIL ? JOB_CLI_EXIT_INPUT : JOB_CLI_EXIT_OK;
    }
done:
    job_batch_eval_release(&ev);
    job__batch_scenes_release(&scenes);
    job_batch_release(&batch);
    job_batch_release(&baseline);
    return rc;
}
