/* `bvhopt batch --slurm`: the scenes of a batch as the tasks of one Slurm job array instead
 * of one after another in this process (cli_batch.h).
 *
 * The submitting run writes OUT/.slurm/task.sh ("exec "$@"": sbatch insists on a script,
 * and one that interprets nothing keeps every argument as it was) and runs
 *   sbatch --array=0-(N-1) --wait --parsable --job-name=bvhopt-batch
 *          --output=OUT/.slurm/task-%A_%a.out [--partition P] [--time MIN]
 *          [--cpus-per-task THREADS] OUT/.slurm/task.sh BVHOPT batch ARGS... --slurm-task N
 * as a child process with an argv (posix_spawn; no shell parses it), where BVHOPT is this
 * program (/proc/self/exe) and ARGS the command line it was given, so every task lists DIR
 * again and runs scene $SLURM_ARRAY_TASK_ID with the same options. A task writes its row as
 * a one-row baseline document (batch_json.c) to OUT/<scene>/batch_row.json; when sbatch
 * returns, those files are read back in scene order. Slurm's own environment (SLURM_CONF)
 * is inherited; the scheduler's working folder for the tasks is this one, so DIR, OUT and
 * this program must be reachable under the same names on every node (a shared file
 * system). */
#include "cli_batch.h"
#include "cli_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

#define CMD "batch"

/* sbatch's options ahead of the script: a bound for the argv built here. */
#define MAX_SBATCH_OPTIONS 12
/* A Slurm job id: digits, and a 64-bit one at most. */
#define JOB_ID_SIZE 24

/* ---- options ---- */

int job__batch_slurm_option(int argc, char **argv, int *i, const job_cli_io *io,
                            job__batch_slurm_options *s) {
    const char *v = NULL;
    if (strcmp(argv[*i], "--slurm") == 0) {
        s->enabled = true;
        return 0;
    }
    const struct {
        const char *option;
        const char *what;
        const char **dst;
    } words[] = {
        {"--sbatch", "program", &s->sbatch},
        {"--slurm-partition", "partition name", &s->partition},
    };
    for (size_t k = 0; k < sizeof words / sizeof words[0]; ++k) {
        if (job__cli_option(argc, argv, i, words[k].option, &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s needs a %s", words[k].option,
                                     words[k].what);
            }
            *words[k].dst = v;
            return 0;
        }
    }
    if (job__cli_option(argc, argv, i, "--slurm-time", &v)) {
        if (!job__cli_parse_u32(v, 1, 100000000, &s->time_minutes)) {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 CMD ": --slurm-time must be whole minutes >= 1, got '%s'",
                                 v ? v : "");
        }
        return 0;
    }
    if (job__cli_option(argc, argv, i, "--slurm-task", &v)) {
        if (!job__cli_parse_u32(v, 1, UINT32_MAX, &s->task_scenes)) {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 CMD ": --slurm-task needs the scene count, got '%s'", v ? v : "");
        }
        s->task = true;
        return 0;
    }
    return -1;
}

/* An executable regular file. */
static bool is_program(const char *path) {
    struct stat sb;
    return stat(path, &sb) == 0 && S_ISREG(sb.st_mode) && access(path, X_OK) == 0;
}

/* name as execvp would find it: itself when it holds a '/', else in a PATH folder. */
static bool find_program(const char *name, char *buf, size_t size) {
    if (strchr(name, '/') != NULL) {
        return is_program(name) && (size_t)snprintf(buf, size, "%s", name) < size;
    }
    const char *path = getenv("PATH");
    for (const char *p = path ? path : "/usr/bin:/bin"; p != NULL;) {
        const char *end = strchr(p, ':');
        size_t n = end ? (size_t)(end - p) : strlen(p);
        int w = n == 0 ? snprintf(buf, size, "./%s", name)
                       : snprintf(buf, size, "%.*s/%s", (int)n, p, name);
        if (w > 0 && (size_t)w < size && is_program(buf)) {
            return true;
        }
        p = end ? end + 1 : NULL;
    }
    buf[0] = '\0';
    return false;
}

int job__batch_slurm_options_check(const job_cli_io *io, job__batch_slurm_options *s) {
    if (!s->enabled && !s->task && (s->sbatch || s->partition || s->time_minutes)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": --sbatch, --slurm-partition and --slurm-time need --slurm");
    }
    if (!s->enabled || s->task) {
        return -1; /* a task never submits: its node need not have sbatch */
    }
    if (s->sbatch) {
        if (!find_program(s->sbatch, s->sbatch_path, sizeof s->sbatch_path)) {
            return job__cli_fail(io, JOB_CLI_EXIT_INPUT,
                                 CMD ": --sbatch: '%s' is not an executable file (or not on "
                                     "PATH)",
                                 s->sbatch);
        }
    } else if (!find_program("sbatch", s->sbatch_path, sizeof s->sbatch_path)) {
        return job__cli_fail(io, JOB_CLI_EXIT_INPUT,
                             CMD ": --slurm: sbatch is not on PATH (install Slurm's client, "
                                 "slurm-client on Debian, or name it with --sbatch PATH)");
    }
    return -1;
}

/* ---- small text helpers ---- */

/* The last non-empty line of text into buf ("" when none). */
static void last_line(const char *text, char *buf, size_t size) {
    const char *end = text + strlen(text);
    while (end > text && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' ')) {
        --end;
    }
    const char *start = end;
    while (start > text && start[-1] != '\n') {
        --start;
    }
    (void)snprintf(buf, size, "%.*s", (int)(end - start), start);
}

/* text with its line breaks as "; ", trailing ones dropped, into buf. */
static void one_line(const char *text, char *buf, size_t size) {
    size_t o = 0;
    for (const char *p = text; *p && o + 3 < size; ++p) {
        if (*p != '\n') {
            buf[o++] = *p;
        } else if (p[1] != '\0' && p[1] != '\n') {
            buf[o++] = ';';
            buf[o++] = ' ';
        }
    }
    buf[o] = '\0';
}

/* The job id at the start of sbatch --parsable's output ("123" or "123;cluster"). */
static bool parse_job_id(const char *text, char id[JOB_ID_SIZE]) {
    size_t n = strspn(text, "0123456789");
    if (n == 0 || n >= JOB_ID_SIZE || (text[n] != '\0' && strchr(";\r\n", text[n]) == NULL)) {
        return false;
    }
    memcpy(id, text, n);
    id[n] = '\0';
    return true;
}

/* ---- gathering the rows ---- */

/* OUT/.slurm/task-<job_id>_<k>.out (malloc'd), as --output names it. */
static char *task_output_path(const char *out_dir, const char *job_id, size_t k) {
    char name[64];
    (void)snprintf(name, sizeof name, JOB_BATCH_SLURM_DIR "/task-%s_%zu.out", job_id, k);
    return job__batch_path_join(out_dir, name);
}

/* " (task output: PATH, ending 'LINE')", or that it is missing, into buf. */
static void describe_output(const char *path, char *buf, size_t size) {
    char *text = NULL;
    size_t len = 0;
    if (path == NULL || job__batch_read_file(path, &text, &len, NULL) != BO_OK) {
        (void)snprintf(buf, size, " (no task output at %s: the task never started?)",
                       path ? path : "OUT/" JOB_BATCH_SLURM_DIR);
        return;
    }
    char last[200];
    last_line(text, last, sizeof last);
    free(text);
    (void)snprintf(buf, size, " (task output: %s%s%s%s)", path, last[0] ? ", ending '" : "", last,
                   last[0] ? "'" : "");
}

/* A failed row for scene stem of task job_id_k: what went wrong, then its output. */
static void slurm_failed_row(job_batch_row *row, const char *stem, const char *out_path,
                             const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static void slurm_failed_row(job_batch_row *row, const char *stem, const char *out_path,
                             const char *fmt, ...) {
    memset(row, 0, sizeof *row);
    (void)snprintf(row->name, sizeof row->name, "%s", stem);
    row->failed = true;
    (void)snprintf(row->fail_reason, sizeof row->fail_reason, "slurm");
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(row->error, sizeof row->error, fmt, ap);
    va_end(ap);
    size_t used = strlen(row->error);
    describe_output(out_path, row->error + used, sizeof row->error - used);
}

/* Whether ran_on is "slurm:HOST/<task>", task being "<job_id>_<k>". */
static bool ran_on_is(const char *ran_on, const char *task) {
    size_t n = strlen(ran_on), t = strlen(task);
    return strncmp(ran_on, "slurm:", 6) == 0 && n > t + 6 && ran_on[n - t - 1] == '/' &&
           strcmp(ran_on + n - t, task) == 0;
}

/* Task k's row for scene stem, from row_path (a failed row when it is not one). */
static void read_row(const char *row_path, const char *out_path, const char *stem, const char *task,
                     job_batch_row *row) {
    char *text = NULL;
    size_t len = 0;
    bo_error e;
    bo_error_clear(&e);
    job_batch b;
    job_batch_init(&b);
    if (job__batch_read_file(row_path, &text, &len, &e) != BO_OK) {
        if (e.saved_errno == ENOENT) {
            slurm_failed_row(row, stem, out_path,
                             "slurm task %s wrote no row (it crashed, was killed or ran out of "
                             "time)",
                             task);
        } else {
            slurm_failed_row(row, stem, out_path, "slurm task %s: %s", task, e.message);
        }
    } else if (job_batch_baseline_parse(text, len, row_path, &b, &e) != BO_OK) {
        slurm_failed_row(row, stem, out_path, "slurm task %s: its row file is not a row: %s", task,
                         e.message);
    } else if (b.n_rows != 1 || strcmp(b.rows[0].name, stem) != 0) {
        slurm_failed_row(row, stem, out_path,
                         "slurm task %s: its row file %s holds %zu rows, not just scene '%s'", task,
                         row_path, b.n_rows, stem);
    } else if (!ran_on_is(b.rows[0].ran_on, task)) {
        slurm_failed_row(row, stem, out_path,
                         "slurm task %s: the row file %s is another run's (ran_on '%s')", task,
                         row_path, b.rows[0].ran_on);
    } else {
        *row = b.rows[0];
    }
    job_batch_release(&b);
    free(text);
}

/* OUT/<stem>/batch_row.json (malloc'd). */
static char *row_file_path(const char *out_dir, const char *stem) {
    char *dir = job__batch_path_join(out_dir, stem);
    char *path = dir ? job__batch_path_join(dir, JOB_BATCH_ROW_FILE) : NULL;
    free(dir);
    return path;
}

bo_status job__batch_slurm_gather(const char *out_dir, const job__batch_scenes *scenes,
                                  const char *job_id, job_batch *batch, bo_error *err) {
    bo_status st = BO_OK;
    for (size_t k = 0; st == BO_OK && k < scenes->n; ++k) {
        char stem[JOB_BATCH_NAME_SIZE], task[JOB_ID_SIZE + 24];
        job__batch_scene_stem(scenes->names[k], stem);
        (void)snprintf(task, sizeof task, "%s_%zu", job_id, k);
        char *row_path = row_file_path(out_dir, stem);
        char *out_path = task_output_path(out_dir, job_id, k);
        job_batch_row row;
        if (row_path == NULL || out_path == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        } else {
            read_row(row_path, out_path, stem, task, &row);
            if (row.ran_on[0] == '\0') {
                (void)snprintf(row.ran_on, sizeof row.ran_on, "slurm:/%s", task); /* host unknown */
            }
            st = job_batch_add(batch, &row, err);
        }
        free(out_path);
        free(row_path);
    }
    return st;
}

/* ---- submitting ---- */

/* Runs argv[0] with argv (no shell), stdin from /dev/null, stdout and stderr into files,
 * and waits for it; its wait status into *status. */
static bo_status spawn_wait(char *const argv[], const char *out_path, const char *err_path,
                            int *status, bo_error *err) {
    posix_spawn_file_actions_t fa;
    if (posix_spawn_file_actions_init(&fa) != 0) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory starting %s", argv[0]);
    }
    const int wflags = O_WRONLY | O_CREAT | O_TRUNC;
    int rc = posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    if (rc == 0) {
        rc = posix_spawn_file_actions_addopen(&fa, 1, out_path, wflags, 0644);
    }
    if (rc == 0) {
        rc = posix_spawn_file_actions_addopen(&fa, 2, err_path, wflags, 0644);
    }
    pid_t pid = 0;
    if (rc == 0) {
        rc = posix_spawn(&pid, argv[0], &fa, NULL, argv, environ);
    }
    (void)posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) {
        return bo_error_set(err, BO_ERR_EXTERNAL, "cannot run %s: %s", argv[0], strerror(rc));
    }
    pid_t got = 0;
    do {
        got = waitpid(pid, status, 0);
    } while (got < 0 && errno == EINTR);
    if (got != pid) {
        return bo_error_set(err, BO_ERR_INTERNAL, "waiting for %s (pid %ld): %s", argv[0],
                            (long)pid, strerror(errno));
    }
    return BO_OK;
}

/* The files of the submission, in OUT/.slurm (absolute paths: sbatch resolves --output in
 * the task's folder). */
typedef struct submission {
    char dir[PATH_MAX];         /* OUT/.slurm, absolute */
    char script[PATH_MAX + 16]; /* dir/task.sh */
    char sbatch_out[PATH_MAX + 16], sbatch_err[PATH_MAX + 16];
    char output_opt[2 * PATH_MAX + 32]; /* --output=dir/task-%A_%a.out, '%' escaped */
    char exe[PATH_MAX];                 /* this program */
} submission;

/* OUT/.slurm made, the task script written, every path filled. */
static bo_status prepare(const char *out_dir, submission *sub, bo_error *err) {
    char *dir = job__batch_path_join(out_dir, JOB_BATCH_SLURM_DIR);
    if (dir == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    bo_status st = job__batch_make_dirs(dir, err);
    if (st == BO_OK && realpath(dir, sub->dir) == NULL) {
        st = bo_error_set(err, BO_ERR_IO, "cannot resolve the folder '%s': %s", dir,
                          strerror(errno));
    }
    free(dir);
    ssize_t n = st == BO_OK ? readlink("/proc/self/exe", sub->exe, sizeof sub->exe - 1) : 0;
    if (st == BO_OK && (n <= 0 || (size_t)n >= sizeof sub->exe - 1)) {
        st = bo_error_set(err, BO_ERR_EXTERNAL, "cannot find this program (/proc/self/exe): %s",
                          n < 0 ? strerror(errno) : "path too long");
    }
    if (st == BO_OK) {
        sub->exe[n] = '\0';
    }
    /* A backslash turns off all of --output's patterns, so it cannot be escaped. */
    if (st == BO_OK && strchr(sub->dir, '\\') != NULL) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG,
                          "--slurm: the --out folder '%s' holds a '\\', which sbatch's --output "
                          "cannot take",
                          sub->dir);
    }
    if (st == BO_OK) {
        size_t o = (size_t)snprintf(sub->output_opt, sizeof sub->output_opt, "--output=");
        for (const char *p = sub->dir; *p; ++p) {
            sub->output_opt[o++] = *p;
            if (*p == '%') {
                sub->output_opt[o++] = '%'; /* "%%" is a literal '%' */
            }
        }
        (void)snprintf(sub->output_opt + o, sizeof sub->output_opt - o, "/task-%%A_%%a.out");
        (void)snprintf(sub->script, sizeof sub->script, "%s/task.sh", sub->dir);
        (void)snprintf(sub->sbatch_out, sizeof sub->sbatch_out, "%s/sbatch.out", sub->dir);
        (void)snprintf(sub->sbatch_err, sizeof sub->sbatch_err, "%s/sbatch.err", sub->dir);
        st = job__batch_write_text(sub->script, "--slurm: the task script",
                                   "#!/bin/sh\n"
                                   "# bvhopt batch --slurm: runs its arguments, the task's "
                                   "bvhopt command line\n"
                                   "exec \"$@\"\n",
                                   err);
    }
    return st;
}

/* Removes the row files an earlier run left, so that only this job's rows are read. */
static bo_status remove_old_rows(const char *out_dir, const job__batch_scenes *scenes,
                                 bo_error *err) {
    bo_status st = BO_OK;
    for (size_t k = 0; st == BO_OK && k < scenes->n; ++k) {
        char stem[JOB_BATCH_NAME_SIZE];
        job__batch_scene_stem(scenes->names[k], stem);
        char *path = row_file_path(out_dir, stem);
        if (path == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        } else if (unlink(path) != 0 && errno != ENOENT) {
            st = bo_error_set(err, BO_ERR_IO, "cannot remove the old row file '%s': %s", path,
                              strerror(errno));
        }
        free(path);
    }
    return st;
}

/* sbatch's argv (see the top of the file) into argv; strings in bufs. */
static char **sbatch_argv(const job__batch_options *o, size_t n_scenes, submission *sub,
                          char bufs[4][64]) {
    char **argv = calloc((size_t)o->argc + MAX_SBATCH_OPTIONS + 8, sizeof *argv);
    if (argv == NULL) {
        return NULL;
    }
    size_t a = 0;
    argv[a++] = (char *)o->slurm.sbatch_path;
    (void)snprintf(bufs[0], 64, "--array=0-%zu", n_scenes - 1);
    argv[a++] = bufs[0];
    argv[a++] = "--wait";
    argv[a++] = "--parsable";
    argv[a++] = "--job-name=bvhopt-batch";
    argv[a++] = sub->output_opt;
    if (o->slurm.partition) {
        argv[a++] = "--partition";
        argv[a++] = (char *)o->slurm.partition;
    }
    if (o->slurm.time_minutes > 0) {
        (void)snprintf(bufs[1], 64, "--time=%u", (unsigned)o->slurm.time_minutes);
        argv[a++] = bufs[1];
    }
    if (o->spec.threads > 0) { /* the task's render threads get their cores */
        (void)snprintf(bufs[2], 64, "--cpus-per-task=%u", (unsigned)o->spec.threads);
        argv[a++] = bufs[2];
    }
    argv[a++] = sub->script;
    argv[a++] = sub->exe;
    for (int k = 0; k < o->argc; ++k) {
        argv[a++] = o->argv[k];
    }
    argv[a++] = "--slurm-task";
    (void)snprintf(bufs[3], 64, "%zu", n_scenes);
    argv[a++] = bufs[3];
    argv[a] = NULL;
    return argv;
}

/* Runs sbatch and reads the job id it printed into job_id. */
static bo_status submit(const job__batch_options *o, size_t n_scenes, submission *sub,
                        char job_id[JOB_ID_SIZE], bo_error *err) {
    char bufs[4][64];
    char **argv = sbatch_argv(o, n_scenes, sub, bufs);
    if (argv == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    int status = 0;
    bo_status st = spawn_wait(argv, sub->sbatch_out, sub->sbatch_err, &status, err);
    free(argv);
    char *out = NULL, *errs = NULL;
    size_t len = 0;
    st = st == BO_OK ? job__batch_read_file(sub->sbatch_out, &out, &len, err) : st;
    st = st == BO_OK ? job__batch_read_file(sub->sbatch_err, &errs, &len, err) : st;
    bool have_id = st == BO_OK && parse_job_id(out, job_id);
    char said[400];
    one_line(errs ? errs : "", said, sizeof said);
    if (st == BO_OK && WIFSIGNALED(status)) {
        /* The job may still be running: its rows would come too late to read. */
        st = bo_error_set(err, BO_ERR_EXTERNAL, "--slurm: %s was killed by signal %d%s%s%s",
                          o->slurm.sbatch_path, WTERMSIG(status),
                          have_id ? " (its job may still run: scancel " : "", have_id ? job_id : "",
                          have_id ? ")" : "");
    } else if (st == BO_OK && !have_id) {
        st = bo_error_set(err, BO_ERR_EXTERNAL, "--slurm: %s submitted no job (exit %d): %s",
                          o->slurm.sbatch_path, WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                          said[0] ? said : "it printed no job id");
    }
    /* Else a non-zero exit only says that some task failed: the rows tell which. */
    free(errs);
    free(out);
    return st;
}

bo_status job__batch_slurm_run(const job__batch_options *o, const job__batch_scenes *scenes,
                               job_batch *batch, bo_error *err) {
    submission *sub = calloc(1, sizeof *sub); /* its paths are large for a stack */
    if (sub == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    char job_id[JOB_ID_SIZE] = "";
    bo_status st = prepare(o->out_dir, sub, err);
    st = st == BO_OK ? remove_old_rows(o->out_dir, scenes, err) : st;
    st = st == BO_OK ? submit(o, scenes->n, sub, job_id, err) : st;
    st = st == BO_OK ? job__batch_slurm_gather(o->out_dir, scenes, job_id, batch, err) : st;
    free(sub);
    return st;
}

/* ---- inside a task ---- */

/* $name as a whole decimal number (digits only, < 2^63) into *out. */
static bool env_number(const char *name, uint64_t *out) {
    const char *v = getenv(name);
    return v != NULL && job__cli_parse_u64(v, 0, (uint64_t)INT64_MAX, out);
}

bo_status job__batch_slurm_task(const job__batch_options *o, const job__batch_scenes *scenes,
                                const job_cli_io *io, bo_error *err) {
    uint64_t idx = 0, job = 0;
    if (!env_number("SLURM_ARRAY_TASK_ID", &idx) || !env_number("SLURM_ARRAY_JOB_ID", &job)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "--slurm-task runs as a task of a Slurm job array "
                            "(SLURM_ARRAY_TASK_ID and SLURM_ARRAY_JOB_ID are not set)");
    }
    if (scenes->n != o->slurm.task_scenes) { /* then index idx is another scene */
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "task %llu: '%s' holds %zu scenes now, the submitting run listed %u",
                            (unsigned long long)idx, o->dir, scenes->n,
                            (unsigned)o->slurm.task_scenes);
    }
    if (idx >= scenes->n) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "task %llu: '%s' has only %zu scenes",
                            (unsigned long long)idx, o->dir, scenes->n);
    }
    char host[256] = "";
    if (gethostname(host, sizeof host - 1) != 0) {
        (void)snprintf(host, sizeof host, "unknown");
    }
    job_batch_row row;
    job__batch_run_scene(o, scenes->names[idx], &row);
    (void)snprintf(row.ran_on, sizeof row.ran_on, "slurm:%.40s/%llu_%llu", host,
                   (unsigned long long)job, (unsigned long long)idx);
    job_batch one;
    job_batch_init(&one);
    char *text = NULL, *path = row_file_path(o->out_dir, row.name);
    bo_status st =
        path ? job_batch_add(&one, &row, err) : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    st = st == BO_OK ? job_batch_baseline_json(&one, &text, err) : st;
    st = st == BO_OK ? job__batch_write_text(path, "the task's row file", text, err) : st;
    if (st == BO_OK) {
        job__cli_print(io, "bvhopt batch: task %llu: scene %s %s%s, ran on %s, row in %s\n",
                       (unsigned long long)idx, row.name, row.failed ? "failed: " : "ok",
                       row.failed ? row.fail_reason : "", row.ran_on, path);
    }
    free(text);
    free(path);
    job_batch_release(&one);
    return st;
}
