/* `bvhopt batch DIR ...`: the nightly regression batch without the daemon. Every *.pov in
 * DIR (sorted by name, not recursive, hidden files skipped) runs through job_pipeline_run
 * with one job_spec, writing its artifacts into OUT/<scene>/; the rows are then judged
 * against a baseline (jobs/batch_eval.h), the Markdown summary goes to stdout, and the
 * requested files (baseline, JSON, Markdown, JUnit) are written atomically. A scene whose
 * pipeline fails is a failed row and the batch goes on. Exit 0 when the verdict is pass or
 * warn, 1 on fail (or bad input: an unreadable DIR or baseline), 2 on a usage error. */
#include "build_run.h"
#include "cli_internal.h"
#include "file_atomic.h"
#include "jobs/batch_eval.h"
#include "jobs/job_pipeline.h"
#include "jobs/job_spec.h"
#include "scene_load.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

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
    "  --wall-seconds S --reference povray|none\n";

typedef struct batch_options {
    const char *dir;
    const char *baseline_path;
    const char *write_baseline_path;
    const char *out_dir;
    const char *json_path;
    const char *markdown_path;
    const char *junit_path;
    job_spec spec;
    job_batch_thresholds th;
    job__library_paths lib;
} batch_options;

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
    return -1;
}

/* "a/b" from a and b (malloc'd); NULL when out of memory. */
static char *path_join(const char *a, const char *b) {
    size_t na = strlen(a), nb = strlen(b);
    char *p = malloc(na + nb + 2);
    if (p != NULL) {
        (void)snprintf(p, na + nb + 2, "%s/%s", a, b);
    }
    return p;
}

/* mkdir that accepts an existing folder. */
static bo_status make_dir(const char *path, bo_error *err) {
    if (mkdir(path, 0777) == 0) {
        return BO_OK;
    }
    int e = errno;
    struct stat sb;
    if (e == EEXIST && stat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
        return BO_OK;
    }
    bo_status st = bo_error_set(err, BO_ERR_IO, "cannot create the folder '%s': %s", path,
                                e == EEXIST ? "a file of that name exists" : strerror(e));
    if (err) {
        err->saved_errno = e;
    }
    return st;
}

/* mkdir -p. */
static bo_status make_dirs(const char *path, bo_error *err) {
    char *p = path_join(path, "");
    if (p == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    bo_status st = BO_OK;
    for (char *s = p + 1; *s && st == BO_OK; ++s) {
        if (*s == '/') {
            *s = '\0';
            st = make_dir(p, err);
            *s = '/';
            while (s[1] == '/') {
                ++s;
            }
        }
    }
    free(p);
    return st;
}

static int compare_names(const void *a, const void *b) {
    return strcmp(*(char *const *)a, *(char *const *)b);
}

typedef struct scene_list {
    char **names; /* file names in DIR, sorted */
    size_t n, cap;
} scene_list;

static void scene_list_release(scene_list *l) {
    for (size_t k = 0; k < l->n; ++k) {
        free(l->names[k]);
    }
    free(l->names);
}

/* The *.pov regular files of dir (no hidden ones), sorted by name. */
static bo_status list_scenes(const char *dir, scene_list *out, bo_error *err) {
    DIR *d = opendir(dir);
    if (d == NULL) {
        return bo_error_set(err, BO_ERR_IO, "cannot open the folder '%s': %s", dir,
                            strerror(errno));
    }
    bo_status st = BO_OK;
    while (st == BO_OK) {
        errno = 0;
        const struct dirent *ent = readdir(d);
        if (ent == NULL) {
            break;
        }
        const char *name = ent->d_name;
        size_t n = strlen(name);
        if (name[0] == '.' || n <= 4 || !job__path_is_pov(name)) {
            continue;
        }
        char *path = path_join(dir, name);
        struct stat sb;
        bool regular = path != NULL && stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
        free(path);
        if (!regular) {
            continue;
        }
        if (out->n == out->cap) {
            size_t cap = out->cap ? 2 * out->cap : 32;
            char **names = realloc(out->names, cap * sizeof *names);
            if (names == NULL) {
                st = bo_error_set(err, BO_ERR_NOMEM, "out of memory listing '%s'", dir);
                break;
            }
            out->names = names;
            out->cap = cap;
        }
        out->names[out->n] = malloc(n + 1);
        if (out->names[out->n] == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "out of memory listing '%s'", dir);
            break;
        }
        memcpy(out->names[out->n++], name, n + 1);
    }
    if (st == BO_OK && errno != 0) {
        st = bo_error_set(err, BO_ERR_IO, "cannot read the folder '%s': %s", dir, strerror(errno));
    }
    (void)closedir(d);
    if (st == BO_OK && out->n > 0) {
        qsort(out->names, out->n, sizeof *out->names, compare_names);
    }
    return st;
}

/* Reads the whole of path (malloc'd, NUL-terminated) into *text, its length into *len. */
static bo_status read_file(const char *path, char **text, size_t *len, bo_error *err) {
    *text = NULL;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return bo_error_set(err, BO_ERR_IO, "cannot read '%s': %s", path, strerror(errno));
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    bo_status st =
        buf ? BO_OK : bo_error_set(err, BO_ERR_NOMEM, "out of memory reading '%s'", path);
    while (st == BO_OK) {
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap) {
            break;
        }
        char *bigger = realloc(buf, 2 * cap + 1);
        if (bigger == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "out of memory reading '%s'", path);
        } else {
            buf = bigger;
            cap *= 2;
        }
    }
    if (st == BO_OK && ferror(f)) {
        st = bo_error_set(err, BO_ERR_IO, "cannot read '%s': read error", path);
    }
    (void)fclose(f); /* read-only: nothing to lose */
    if (st != BO_OK) {
        free(buf);
        return st;
    }
    buf[n] = '\0';
    *text = buf;
    *len = n;
    return BO_OK;
}

static bo_status read_baseline(const char *path, job_batch *out, bo_error *err) {
    char *text = NULL;
    size_t len = 0;
    bo_status st = read_file(path, &text, &len, err);
    if (st == BO_OK) {
        st = job_batch_baseline_parse(text, len, path, out, err);
    }
    free(text);
    return st;
}

/* The result's numbers as a batch row needs them: finite and >= 0. */
static bool numbers_ok(const job_pipeline_result *res) {
    const double v[] = {res->sah_cost_before, res->sah_cost_after, res->render_seconds,
                        res->mean_error};
    for (size_t k = 0; k < sizeof v / sizeof v[0]; ++k) {
        if (!isfinite(v[k]) || v[k] < 0.0) {
            return false;
        }
    }
    return true;
}

/* Runs one scene (file name `file` in o->dir) and appends its row. Only a failure to add
 * the row is returned: the scene's own failure is the row's. */
static bo_status run_scene(const batch_options *o, const char *file, job_batch *batch,
                           bo_error *err) {
    job_batch_row row;
    memset(&row, 0, sizeof row);
    size_t stem = strlen(file) - 4;
    (void)snprintf(row.name, sizeof row.name, "%.*s", (int)stem, file);
    job_spec spec = o->spec;
    if (job_spec_scene_name_is_valid(row.name)) { /* then it fits: at most 64 bytes */
        memcpy(spec.scene, row.name, strlen(row.name) + 1);
    }
    char *scene_path = path_join(o->dir, file);
    char *out_dir = path_join(o->out_dir, row.name);
    job_pipeline_result *res = calloc(1, sizeof *res);
    bo_error job_err;
    bo_error_clear(&job_err);
    double t0 = job__build_now_seconds();
    bo_status st = BO_OK;
    if (scene_path == NULL || out_dir == NULL || res == NULL) {
        st = BO_ERR_NOMEM;
        (void)bo_error_set(&job_err, st, "out of memory");
    }
    if (st == BO_OK) {
        st = make_dir(out_dir, &job_err);
    }
    if (st == BO_OK) {
        job_pipeline_input in;
        memset(&in, 0, sizeof in);
        in.spec = &spec;
        in.scene_path = scene_path;
        in.include_dirs = o->lib.dirs;
        in.n_include_dirs = o->lib.n;
        in.confined = o->lib.confined;
        in.out_dir = out_dir;
        st = job_pipeline_run(&in, NULL, res, &job_err);
    }
    if (st == BO_OK && !numbers_ok(res)) {
        st = bo_error_set(&job_err, BO_ERR_INTERNAL,
                          "the pipeline reported a cost, time or error that is negative or not "
                          "finite");
    }
    if (st == BO_OK) {
        row.triangles = res->triangles;
        row.sah_cost_before = res->sah_cost_before;
        row.sah_cost_after = res->sah_cost_after;
        row.render_seconds = res->render_seconds;
        row.compared = res->compared;
        row.pass = res->pass;
        row.mean_error = res->mean_error;
    } else {
        row.failed = true;
        const char *reason = res && res->fail_reason ? res->fail_reason
                             : st == BO_ERR_IO       ? "io_error"
                             : st == BO_ERR_NOMEM    ? "out_of_memory"
                                                     : "internal";
        (void)snprintf(row.fail_reason, sizeof row.fail_reason, "%s", reason);
        (void)snprintf(row.error, sizeof row.error, "%s",
                       job_err.message[0] ? job_err.message : bo_status_text(st));
    }
    row.total_seconds =
        res && res->total_seconds > 0 ? res->total_seconds : job__build_now_seconds() - t0;
    if (row.total_seconds < 0) {
        row.total_seconds = 0;
    }
    job_pipeline_result_release(res);
    free(res);
    free(out_dir);
    free(scene_path);
    return job_batch_add(batch, &row, err);
}

typedef bo_status (*render_fn)(const job_batch_eval *ev, char **out, bo_error *err);

/* Writes text to path atomically; option names the flag for the message. */
static bo_status write_text(const char *path, const char *option, const char *text, bo_error *err) {
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(path, &f, err);
    if (st == BO_OK) {
        (void)fputs(text, job__file_atomic_stream(f)); /* checked by commit */
        st = job__file_atomic_commit(f, err);
    }
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: ", option);
    }
    return st;
}

static bo_status write_outputs(const batch_options *o, const job_batch *batch,
                               const job_batch_eval *ev, bo_error *err) {
    char *text = NULL;
    bo_status st = BO_OK;
    if (o->write_baseline_path) {
        st = job_batch_baseline_json(batch, &text, err);
        st = st == BO_OK ? write_text(o->write_baseline_path, "--write-baseline", text, err) : st;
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
        st = st == BO_OK ? write_text(files[k].path, files[k].option, text, err) : st;
        free(text);
        text = NULL;
    }
    return st;
}

int job__cli_batch(int argc, char **argv, const job_cli_io *io) {
    batch_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_batch_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    bo_error err;
    bo_error_clear(&err);
    job_batch baseline, batch;
    job_batch_init(&baseline);
    job_batch_init(&batch);
    job_batch_eval ev;
    memset(&ev, 0, sizeof ev);
    scene_list scenes = {NULL, 0, 0};
    bo_status st = BO_OK;
    if (o.baseline_path) {
        st = read_baseline(o.baseline_path, &baseline, &err);
    }
    st = st == BO_OK ? list_scenes(o.dir, &scenes, &err) : st;
    if (st == BO_OK && scenes.n == 0) {
        st = bo_error_set(&err, BO_ERR_NOT_FOUND, "no .pov scenes in '%s'", o.dir);
    }
    for (size_t k = 0; st == BO_OK && k < scenes.n; ++k) {
        size_t n = strlen(scenes.names[k]) - 4;
        char stem[JOB_BATCH_NAME_SIZE];
        (void)snprintf(stem, sizeof stem, "%.*s", (int)(n < sizeof stem ? n : sizeof stem - 1),
                       scenes.names[k]);
        st = n < sizeof stem ? job_batch_name_check(stem, &err)
                             : bo_error_set(&err, BO_ERR_INVALID_ARG, "scene name too long");
        if (st != BO_OK) {
            bo_error_prefix(&err, "%s: ", o.dir);
        }
    }
    st = st == BO_OK ? make_dirs(o.out_dir, &err) : st;
    for (size_t k = 0; st == BO_OK && k < scenes.n; ++k) {
        st = run_scene(&o, scenes.names[k], &batch, &err);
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
    scene_list_release(&scenes);
    job_batch_release(&batch);
    job_batch_release(&baseline);
    return rc;
}
