/* The rows of `bvhopt batch --slurm` read back from the tasks' row files
 * (job__batch_slurm_gather), white-box on hand-made OUT folders, without Slurm: a good row
 * kept as written (a scene that failed in its task too), and every way a task can leave no
 * usable row (no file at all, with and without its Slurm output; not JSON; another scene's
 * row; a stale row of an earlier job) turned into a failed row with fail_reason "slurm" whose
 * error names the task and its output file, in scene order. Also the task's own refusals
 * (job__batch_slurm_task): outside an array job, and a scene list that changed since the
 * submission. The end-to-end run on a real cluster is test_cli_batch_slurm.py. */
#include "check.h"
#include "cli_batch.h"
#include "temp_tree.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char out_dir[256];

static void write_file(const char *rel, const char *text) {
    char path[600];
    snprintf(path, sizeof path, "%s/%s", out_dir, rel);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (f) {
        CHECK(fputs(text, f) >= 0);
        CHECK_EQ(fclose(f), 0);
    }
}

static void make_subdir(const char *rel) {
    char path[600];
    snprintf(path, sizeof path, "%s/%s", out_dir, rel);
    CHECK_EQ(mkdir(path, 0700), 0);
}

/* A row file OUT/<folder>/batch_row.json holding row. */
static void write_row(const char *folder, const job_batch_row *row) {
    job_batch one;
    job_batch_init(&one);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_add(&one, row, &err), &err);
    char *text = NULL;
    CHECK_OK(job_batch_baseline_json(&one, &text, &err), &err);
    char rel[300];
    snprintf(rel, sizeof rel, "%s/" JOB_BATCH_ROW_FILE, folder);
    write_file(rel, text ? text : "");
    free(text);
    job_batch_release(&one);
}

static job_batch_row ok_row(const char *name, const char *ran_on) {
    job_batch_row r;
    memset(&r, 0, sizeof r);
    snprintf(r.name, sizeof r.name, "%s", name);
    r.triangles = 28;
    r.sah_cost_before = 8.265533466276848;
    r.sah_cost_after = 8.125;
    r.render_seconds = 0.0005;
    r.total_seconds = 0.01;
    snprintf(r.ran_on, sizeof r.ran_on, "%s", ran_on);
    return r;
}

/* Removes path and everything under it. */

static void check_slurm_failure(const job_batch_row *r, const char *name, const char *task,
                                const char *what) {
    CHECK_STR_EQ(r->name, name);
    CHECK(r->failed);
    CHECK_STR_EQ(r->fail_reason, "slurm");
    char needle[128];
    snprintf(needle, sizeof needle, "slurm task %s", task);
    CHECK_CONTAINS(r->error, needle);
    snprintf(needle, sizeof needle, JOB_BATCH_SLURM_DIR "/task-%s.out", task);
    CHECK_CONTAINS(r->error, needle);
    CHECK_CONTAINS(r->error, what);
    CHECK_EQ(r->triangles, 0);
    CHECK(strncmp(r->ran_on, "slurm:", 6) == 0);
}

static void test_gather(void) {
    static const char *const files[] = {"a_ok.pov",    "b_killed.pov", "c_not_json.pov",
                                        "d_other.pov", "e_stale.pov",  "f_never_ran.pov",
                                        "g_failed.pov"};
    const size_t n = sizeof files / sizeof files[0];
    snprintf(out_dir, sizeof out_dir, "/tmp/bvhopt-gather-XXXXXX");
    CHECK(mkdtemp(out_dir) != NULL);
    make_subdir(JOB_BATCH_SLURM_DIR);
    for (size_t k = 0; k < n; ++k) {
        char stem[JOB_BATCH_NAME_SIZE];
        job__batch_scene_stem(files[k], stem);
        make_subdir(stem);
    }
    job_batch_row r = ok_row("a_ok", "slurm:node-1/77_0");
    write_row("a_ok", &r);
    write_file(JOB_BATCH_SLURM_DIR "/task-77_0.out", "bvhopt batch: task 0: scene a_ok ok\n");
    /* b: killed by Slurm; what it says is the output's last line. */
    write_file(JOB_BATCH_SLURM_DIR "/task-77_1.out",
               "started\nslurmstepd: error: *** JOB 78 ON node-1 CANCELLED DUE TO TIME LIMIT "
               "***\n\n");
    write_file("c_not_json/" JOB_BATCH_ROW_FILE, "{\"format\": ");
    write_file(JOB_BATCH_SLURM_DIR "/task-77_2.out", "");
    r = ok_row("a_ok", "slurm:node-1/77_3");
    write_row("d_other", &r);
    r = ok_row("e_stale", "slurm:node-1/76_4"); /* job 76 wrote it, not 77 */
    write_row("e_stale", &r);
    /* f: no row, no output. g: the scene failed inside its task: a row like any other. */
    r = ok_row("g_failed", "slurm:node-2/77_6");
    r.failed = true;
    r.triangles = 0;
    r.sah_cost_before = r.sah_cost_after = 0;
    snprintf(r.fail_reason, sizeof r.fail_reason, "parse_error");
    snprintf(r.error, sizeof r.error, "g_failed.pov:1:2: expected '{'");
    write_row("g_failed", &r);

    job__batch_scenes scenes = {(char **)files, n, n};
    job_batch batch;
    job_batch_init(&batch);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job__batch_slurm_gather(out_dir, &scenes, "77", &batch, &err), &err);
    CHECK_EQ(batch.n_rows, n);
    if (batch.n_rows == n) {
        const job_batch_row *g = batch.rows;
        CHECK_STR_EQ(g[0].name, "a_ok");
        CHECK(!g[0].failed);
        CHECK_EQ(g[0].triangles, 28);
        CHECK_DBL_EQ(g[0].sah_cost_before, 8.265533466276848);
        CHECK_DBL_EQ(g[0].sah_cost_after, 8.125);
        CHECK_STR_EQ(g[0].ran_on, "slurm:node-1/77_0");
        check_slurm_failure(&g[1], "b_killed", "77_1", "wrote no row");
        CHECK_CONTAINS(g[1].error, "DUE TO TIME LIMIT ***'");
        CHECK_STR_EQ(g[1].ran_on, "slurm:/77_1"); /* the node is not known */
        check_slurm_failure(&g[2], "c_not_json", "77_2", "not a row");
        check_slurm_failure(&g[3], "d_other", "77_3", "not just scene 'd_other'");
        check_slurm_failure(&g[4], "e_stale", "77_4", "another run's (ran_on 'slurm:node-1/76_4')");
        check_slurm_failure(&g[5], "f_never_ran", "77_5", "no task output at");
        CHECK_STR_EQ(g[6].name, "g_failed");
        CHECK(g[6].failed);
        CHECK_STR_EQ(g[6].fail_reason, "parse_error");
        CHECK_STR_EQ(g[6].error, "g_failed.pov:1:2: expected '{'");
        CHECK_STR_EQ(g[6].ran_on, "slurm:node-2/77_6");
    }
    job_batch_release(&batch);
    CHECK(bo_test_remove_tree(out_dir));
}

static void test_task_refusals(void) {
    job__batch_options o;
    memset(&o, 0, sizeof o);
    job_spec_defaults(&o.spec);
    o.dir = "scenes";
    o.out_dir = "/nonexistent/out";
    o.slurm.task = true;
    o.slurm.task_scenes = 3;
    static const char *const files[] = {"a.pov", "b.pov"};
    job__batch_scenes scenes = {(char **)files, 2, 2};
    job_cli_io io = {stdout, stderr};
    bo_error err;
    CHECK_EQ(unsetenv("SLURM_ARRAY_TASK_ID"), 0);
    bo_error_clear(&err);
    CHECK_EQ(job__batch_slurm_task(&o, &scenes, &io, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "SLURM_ARRAY_TASK_ID");
    /* The folder lost a scene between the submission and this task. */
    CHECK_EQ(setenv("SLURM_ARRAY_TASK_ID", "1", 1), 0);
    CHECK_EQ(setenv("SLURM_ARRAY_JOB_ID", "77", 1), 0);
    bo_error_clear(&err);
    CHECK_EQ(job__batch_slurm_task(&o, &scenes, &io, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "'scenes' holds 2 scenes now, the submitting run listed 3");
    o.slurm.task_scenes = 2;
    CHECK_EQ(setenv("SLURM_ARRAY_TASK_ID", "2", 1), 0);
    bo_error_clear(&err);
    CHECK_EQ(job__batch_slurm_task(&o, &scenes, &io, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "task 2: 'scenes' has only 2 scenes");
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_gather),
        BO_TEST(test_task_refusals),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
