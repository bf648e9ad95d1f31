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
#include "jobs/batch_eval.h"
#include "jobs/job_spec.h"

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

static const char *const batch_help =
    "\n"
    "Every DIR/*.pov (sorted by name, not recursive) runs through the job pipeline, its\n"
    "artifacts in OUT/<scene>/; then the rows are judged against the baseline and the\n"
    "Markdown summary is printed. Exit 0 when the verdict is pass or warn, 1 on fail, 2 on\n"
    "a bad command line. A scene that fails fails its row and the batch goes on.\n"
    "\n"
    "  --baseline FILE        judge against the rows a previous --write-baseline (or --json)\n"
    "                         wrote; a scene in it that did not run fails, a new one warns\n"
    "  --write-baseline FILE  write this run's rows as the next baseline\n"
    "  --json FILE            the rows with their verdicts and reasons, and the summary\n"
    "  --markdown FILE        the summary printed on stdout\n"
    "  --junit FILE           JUnit XML: testsuite bvhopt-batch, one testcase per scene\n"
    "  --out DIR              the artifacts folder (default ./batch-out)\n"
    "  -L DIR                 also search DIR for #include files (repeatable)\n"
    "  --confine              includes only from each scene's own folder (no -L)\n"
    "\n"
    "Thresholds (a row fails or warns when a number is strictly above its threshold):\n"
    "  --threshold-cost-fail PCT   SAH cost (built or optimized) worse than the baseline's\n"
    "                              by more than PCT percent fails (default 1)\n"
    "  --threshold-cost-warn PCT   ... warns (default 0.2)\n"
    "  --threshold-mean-error X    a compared image's mean error above X fails (1e-4)\n"
    "  --threshold-comparison fail|ignore  whether the comparison's FAIL fails (fail)\n"
    "  --threshold-render-warn PCT render_seconds slower by more than PCT percent warns\n"
    "                              (default 25; timing never fails a row)\n"
    "  --threshold-render-min S    ... and by more than S seconds (default 0.05)\n"
    "\n"
    "Job settings (job_spec; batch defaults 320 x 240 and --time-limit 2):\n"
    "  --width W --height H --threads N --builder median|sweep|binned --bins N --ct X --ci Y\n"
    "  --optimize true|false --select combined|area|random --batch F --converge N --seed N\n"
    "  --collapse true|false --max-leaf N --time-limit S --max-batches N --target-cost C\n"
    "  --wall-seconds S --reference povray|none\n"
    "\n"
    "Slurm (the scenes as one job array, a task each, instead of one after another here):\n"
    "  --slurm                 submit one array job (sbatch --wait), wait for it, then judge\n"
    "                          and write exactly what a run here would; each row's ran_on is\n"
    "                          slurm:NODE/JOB_TASK. DIR, OUT and this program must have the\n"
    "                          same paths on the nodes (a shared file system). A task that\n"
    "                          leaves no row (crashed, killed, out of time) fails its scene\n"
    "                          with reason slurm, naming its output in OUT/.slurm/\n"
    "  --sbatch PATH           the sbatch to run (default: sbatch on PATH)\n"
    "  --slurm-partition NAME  the partition (default: the cluster's default one)\n"
    "  --slurm-time MINUTES    each task's time limit (default: the partition's)\n"
    "  Slurm's own settings come from its environment (SLURM_CONF and the like).\n";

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
            job__cli_print_usage(io, CMD);
            job__cli_print(io, "%s", batch_help);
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

/* The scenes one after another in this process. */
static bo_status run_in_process(const batch_options *o, const job__batch_scenes *scenes,
                                job_batch *batch, bo_error *err) {
    bo_status st = BO_OK;
    for (size_t k = 0; st == BO_OK && k < scenes->n; ++k) {
        job_batch_row row;
        job__batch_run_scene(o, scenes->names[k], &row);
        st = job_batch_add(batch, &row, err);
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
    if (st == BO_OK) {
        st = o.slurm.enabled ? job__batch_slurm_run(&o, &scenes, &batch, &err)
                             : run_in_process(&o, &scenes, &batch, &err);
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
    job_batch_eval_release(&ev);
    job__batch_scenes_release(&scenes);
    job_batch_release(&batch);
    job_batch_release(&baseline);
    return rc;
}
