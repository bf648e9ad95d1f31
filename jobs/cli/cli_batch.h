/* The pieces of `bvhopt batch` its two executors share: the parsed command line, the scene
 * list, one scene's run into a row, and the file helpers (cli_batch.c, cli_batch_scene.c);
 * and the Slurm executor (cli_batch_slurm.c), which runs each scene as a task of one Slurm
 * job array instead of in this process. Private to the jobs module. */
#ifndef JOBS_CLI_BATCH_H
#define JOBS_CLI_BATCH_H

#include "core/status.h"
#include "jobs/batch_eval.h"
#include "jobs/cli.h"
#include "jobs/job_spec.h"
#include "scene_load.h"

#include <limits.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifndef PATH_MAX
#define PATH_MAX 4096
#endif

/* The file a Slurm task writes its row into, in OUT/<scene>/: a one-row baseline document
 * (job_batch_baseline_json), read back with job_batch_baseline_parse. */
#define JOB_BATCH_ROW_FILE "batch_row.json"
/* OUT's folder for the Slurm job's files (the task script, sbatch's and each task's output).
 * Hidden, so that no scene's folder can be called the same (hidden scenes are skipped). */
#define JOB_BATCH_SLURM_DIR ".slurm"

typedef struct job__batch_slurm_options {
    bool enabled;          /* --slurm */
    const char *sbatch;    /* --sbatch PATH; NULL: sbatch found on PATH */
    const char *partition; /* --slurm-partition NAME; NULL: the cluster's default */
    uint32_t time_minutes; /* --slurm-time MINUTES per task; 0: the partition's limit */
    /* The hidden --slurm-task N: this process is one array task of a --slurm run that
     * listed N scenes; it runs scene $SLURM_ARRAY_TASK_ID and writes its row file. */
    bool task;
    uint32_t task_scenes;
    char sbatch_path[PATH_MAX]; /* the sbatch that runs, resolved by the options check */
} job__batch_slurm_options;

typedef struct job__batch_options {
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
    job__batch_slurm_options slurm;
    /* The whole command line (argv[0] = "batch"), borrowed: the Slurm tasks get it again,
     * so that they run with exactly the options of the submitting run. */
    int argc;
    char **argv;
    /* The in-process run's progress line and Ctrl-C (cli_batch.c), given to each scene's
     * job_pipeline_run; NULL (a Slurm task): none. */
    const struct job_pipeline_hooks *hooks;
} job__batch_options;

typedef struct job__batch_scenes {
    char **names; /* file names in DIR ("a.pov"), sorted with strcmp */
    size_t n, cap;
} job__batch_scenes;

/* The *.pov regular files of dir (hidden ones skipped), sorted by name, into *out (zeroed
 * by the caller; release it on every return). Every stem must be a valid row name
 * (job_batch_name_check), and there must be at least one: BO_ERR_INVALID_ARG and
 * BO_ERR_NOT_FOUND saying so, BO_ERR_IO naming dir, BO_ERR_NOMEM. */
bo_status job__batch_list_scenes(const char *dir, job__batch_scenes *out, bo_error *err);
void job__batch_scenes_release(job__batch_scenes *scenes);

/* The row name of a scene file: its name without ".pov" (fits: list_scenes checked). */
void job__batch_scene_stem(const char *file, char stem[JOB_BATCH_NAME_SIZE]);

/* Runs scene `file` (in o->dir) through the job pipeline with o->spec, its artifacts in
 * OUT/<stem>/ (created; OUT must exist), and fills *row, ran_on empty. Never fails: a scene
 * that fails, or whose folder cannot be made, is a failed row. */
void job__batch_run_scene(const job__batch_options *o, const char *file,
                          job_batch_row *row /* out */);

/* "a/b" (malloc'd); NULL when out of memory. */
char *job__batch_path_join(const char *a, const char *b);

/* mkdir -p; an existing folder is fine. BO_ERR_IO naming the folder, BO_ERR_NOMEM. */
bo_status job__batch_make_dirs(const char *path, bo_error *err);

/* The whole of path, NUL-terminated (malloc'd) in *text and its length in *len. BO_ERR_IO
 * naming path (err->saved_errno set: ENOENT for a missing file), BO_ERR_NOMEM. */
bo_status job__batch_read_file(const char *path, char **text /* out */, size_t *len /* out */,
                               bo_error *err);

/* Writes text to path atomically (file_atomic.h); a failure's message starts with what
 * ("--json: "). */
bo_status job__batch_write_text(const char *path, const char *what, const char *text,
                                bo_error *err);

/* ---- the Slurm executor (cli_batch_slurm.c) ---- */

/* Parses argv[*i] when it is --slurm, --sbatch, --slurm-partition, --slurm-time or the
 * hidden --slurm-task. Returns -1 when it is none of them, 0 when parsed, else the exit
 * status of the usage error it printed ("batch: ..."). */
int job__batch_slurm_option(int argc, char **argv, int *i, const job_cli_io *io,
                            job__batch_slurm_options *s);

/* After parsing: the Slurm options need --slurm; with --slurm (not in a task) finds sbatch
 * (--sbatch, else on PATH) into s->sbatch_path. Returns -1 when fine, else the exit status
 * of the error it printed. */
int job__batch_slurm_options_check(const job_cli_io *io, job__batch_slurm_options *s);

/* The --slurm run: submits one array job with a task per scene (sbatch --array --wait, its
 * argv through posix_spawn, never a shell), waits for it, then appends one row per scene to
 * batch in scene order (job__batch_slurm_gather). OUT exists. Fails only when the job could
 * not run at all (sbatch missing, refused the job, or was killed): BO_ERR_EXTERNAL with
 * sbatch's own message, BO_ERR_IO for the files in OUT/.slurm, BO_ERR_NOMEM. */
bo_status job__batch_slurm_run(const job__batch_options *o, const job__batch_scenes *scenes,
                               job_batch *batch, bo_error *err);

/* Reads the row file OUT/<stem>/batch_row.json of each scene, in order, that task k of
 * Slurm job job_id wrote, and appends its row to batch (ran_on
 * "slurm:HOST/<job_id>_<k>"). A missing or unreadable file, or one holding another scene's
 * row or another job's, becomes a failed row with fail_reason "slurm" and an error naming
 * the task and its output file (OUT/.slurm/task-<job_id>_<k>.out, whose last line it
 * quotes) and ran_on "slurm:/<job_id>_<k>" (the node is not known). Fails only when a row
 * cannot be added (BO_ERR_NOMEM). */
bo_status job__batch_slurm_gather(const char *out_dir, const job__batch_scenes *scenes,
                                  const char *job_id, job_batch *batch, bo_error *err);

/* Inside a task (--slurm-task): runs scene $SLURM_ARRAY_TASK_ID of scenes and writes its
 * row, ran_on set, to OUT/<stem>/batch_row.json; prints one line about it on io->out (the
 * task's Slurm output). A scene that fails is a failed row, not a failure here; that is
 * only a missing task id, a scene list that changed since the submission
 * (BO_ERR_INVALID_ARG), or a row that cannot be written (BO_ERR_IO). */
bo_status job__batch_slurm_task(const job__batch_options *o, const job__batch_scenes *scenes,
                                const job_cli_io *io, bo_error *err);

#endif
