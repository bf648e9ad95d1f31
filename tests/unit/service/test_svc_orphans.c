/* svc_orphans (service/src/svc_orphans.c), white-box, on a made-up jobs folder:
 *   1. svc_orphans_clean_job_dir removes the regular files named *.tmp or *.tmp.* and
 *      nothing else (not report.json, tmp.txt, a.tmpx, a folder or a symlink so named);
 *      a missing folder is no error;
 *   2. svc_orphans_sweep kills a stand-in POV-Ray (a script named povray, leading its own
 *      process group, with a child of its own) named by a job's pid file: both die, the
 *      pid file and the temp files go, the kill is logged;
 *   3. it leaves alone what a pid file names but is not that POV-Ray: a process that is
 *      not POV-Ray, a POV-Ray outside the named group, one with another start time (a
 *      reused pid), a dead pid, a malformed file; each such pid file is removed. */
#include "check.h"
#include "proc_stat.h"
#include "svc_orphans.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static char root[256];   /* this run's folder */
static char jobs[300];   /* root/jobs */
static char povray[300]; /* root/bin/povray, the stand-in */

static void path_of(char *buf, size_t size, const char *a, const char *b) {
    int k = snprintf(buf, size, "%s/%s", a, b);
    if (k < 0 || (size_t)k >= size) {
        fprintf(stderr, "path too long: %s/%s\n", a, b);
        abort();
    }
}

static void write_file(const char *path, const char *text) {
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f != NULL) {
        fputs(text, f);
        CHECK_EQ(fclose(f), 0);
    }
}

static bool exists(const char *path) {
    struct stat sb;
    return lstat(path, &sb) == 0;
}

static void sleep_ms(long ms) {
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

static bool running(long pid) {
    char state = '?';
    long pgrp = 0;
    unsigned long long start = 0;
    return bo_proc_state(pid, &state, &pgrp, &start) && state != 'Z' && state != 'X';
}

static unsigned long long start_of(long pid) {
    char state = '?';
    long pgrp = 0;
    unsigned long long start = 0;
    return bo_proc_state(pid, &state, &pgrp, &start) ? start : 0;
}

/* A child process running argv (own_group: in a process group of its own, as
 * job__povray_render starts POV-Ray). Waits until it has exec'd (its comm changed). */
static pid_t start(const char *const *argv, bool own_group) {
    pid_t pid = fork();
    if (pid == 0) {
        if (own_group && setpgid(0, 0) != 0) {
            _exit(126);
        }
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    CHECK(pid > 0);
    if (own_group && pid > 0) {
        (void)setpgid(pid, pid); /* either side may get there first */
    }
    /* Until exec its comm is this test's; the sweep must see the program's. */
    for (int i = 0; i < 500; ++i) {
        char p[64], comm[64] = "";
        snprintf(p, sizeof p, "/proc/%ld/comm", (long)pid);
        FILE *f = fopen(p, "r");
        if (f != NULL) {
            if (fgets(comm, sizeof comm, f) == NULL) {
                comm[0] = '\0';
            }
            (void)fclose(f);
        }
        if (strncmp(comm, "test_service", 12) != 0 && comm[0] != '\0') {
            break;
        }
        sleep_ms(10);
    }
    return pid;
}

/* Kills (when still running) and reaps a child; returns its wait status. */
static int finish(pid_t pid) {
    int status = 0;
    if (pid > 0) {
        (void)kill(pid, SIGKILL);
        CHECK_EQ(waitpid(pid, &status, 0), pid);
    }
    return status;
}

/* The stand-in's own child (the "sleep 60" it started), found through /proc. */
static long child_of(pid_t parent) {
    char p[96], buf[256] = "";
    snprintf(p, sizeof p, "/proc/%ld/task/%ld/children", (long)parent, (long)parent);
    for (int i = 0; i < 500; ++i) {
        FILE *f = fopen(p, "r");
        if (f != NULL) {
            if (fgets(buf, sizeof buf, f) == NULL) {
                buf[0] = '\0';
            }
            (void)fclose(f);
        }
        long c = strtol(buf, NULL, 10);
        if (c > 0) {
            return c;
        }
        sleep_ms(10);
    }
    return 0;
}

static void make_job(const char *id, char *dir, size_t size) {
    path_of(dir, size, jobs, id);
    CHECK_EQ(mkdir(dir, 0700), 0);
}

static void write_pid_file(const char *dir, long pid, long pgid, unsigned long long start_time) {
    char p[400], text[96];
    path_of(p, sizeof p, dir, "povray.pid");
    snprintf(text, sizeof text, "%ld %ld %llu\n", pid, pgid, start_time);
    write_file(p, text);
}

/* Runs the sweep (with filter, may be NULL) with stderr (the log) captured into log. */
static bo_status sweep_filtered(const svc_job_filter *filter, char *log, size_t size,
                                bo_error *err) {
    char tmpl[] = "/tmp/bo_orphans_log_XXXXXX";
    int fd = mkstemp(tmpl);
    CHECK(fd >= 0);
    fflush(stderr);
    int saved = dup(STDERR_FILENO);
    CHECK(dup2(fd, STDERR_FILENO) >= 0);
    bo_status st = svc_orphans_sweep(jobs, filter, err);
    fflush(stderr);
    CHECK(dup2(saved, STDERR_FILENO) >= 0);
    close(saved);
    ssize_t n = pread(fd, log, size - 1, 0);
    log[n > 0 ? n : 0] = '\0';
    close(fd);
    unlink(tmpl);
    return st;
}

static bo_status sweep_logged(char *log, size_t size, bo_error *err) {
    return sweep_filtered(NULL, log, size, err);
}

static void remove_tree(const char *dir, const char *const *names, size_t n) {
    char p[400];
    for (size_t i = 0; i < n; ++i) {
        path_of(p, sizeof p, dir, names[i]);
        (void)remove(p);
    }
    CHECK_EQ(rmdir(dir), 0);
}

static void test_clean_job_dir(void) {
    char dir[400], p[400];
    make_job("clean", dir, sizeof dir);
    static const char *const gone[] = {"report.json.tmp", "reference.tmp.exr", "povray.tmp.ini",
                                       "povray.tmp.stderr", "povray.pid.tmp"};
    static const char *const kept[] = {"report.json", "tmp.txt", "a.tmpx", "tmp", ".tmp"};
    for (size_t i = 0; i < 5; ++i) {
        path_of(p, sizeof p, dir, gone[i]);
        write_file(p, "x");
        path_of(p, sizeof p, dir, kept[i]);
        write_file(p, "x");
    }
    path_of(p, sizeof p, dir, "folder.tmp.d");
    CHECK_EQ(mkdir(p, 0700), 0);
    path_of(p, sizeof p, dir, "link.tmp");
    CHECK_EQ(symlink("report.json", p), 0);
    size_t n = 99;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(svc_orphans_clean_job_dir(dir, &n, &err), &err);
    CHECK_EQ(n, 5);
    for (size_t i = 0; i < 5; ++i) {
        path_of(p, sizeof p, dir, gone[i]);
        CHECK(!exists(p));
        path_of(p, sizeof p, dir, kept[i]);
        CHECK(exists(p));
    }
    path_of(p, sizeof p, dir, "folder.tmp.d");
    CHECK(exists(p));
    CHECK_EQ(rmdir(p), 0);
    path_of(p, sizeof p, dir, "link.tmp");
    CHECK(exists(p));
    static const char *const rest[] = {"report.json", "tmp.txt", "a.tmpx",
                                       "tmp",         ".tmp",    "link.tmp"};
    remove_tree(dir, rest, 6);
    path_of(p, sizeof p, jobs, "no-such-job");
    n = 99;
    CHECK_OK(svc_orphans_clean_job_dir(p, &n, &err), &err);
    CHECK_EQ(n, 0);
}

static void test_sweep_kills_povray_group(void) {
    char dir[400], p[400];
    make_job("crashed", dir, sizeof dir);
    const char *argv[] = {povray, "+Is.pov", NULL};
    pid_t pov = start(argv, true);
    long grand = child_of(pov);
    CHECK(grand > 0);
    CHECK(svc_orphans_is_povray(pov, pov, start_of(pov)));
    CHECK(svc_orphans_is_povray(pov, pov, 0)); /* an old two-field pid file */
    write_pid_file(dir, pov, pov, start_of(pov));
    path_of(p, sizeof p, dir, "reference.tmp.exr");
    write_file(p, "half an image");
    path_of(p, sizeof p, dir, "scene_done.json");
    write_file(p, "{}");
    char log[8192];
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(sweep_logged(log, sizeof log, &err), &err);
    CHECK(!running(pov)); /* the sweep waited for it; a zombie until reaped here */
    int status = finish(pov);
    CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    for (int i = 0; i < 200 && running(grand); ++i) {
        sleep_ms(10); /* the group's other member, killed by the same kill(-pgid) */
    }
    CHECK(!running(grand));
    path_of(p, sizeof p, dir, "povray.pid");
    CHECK(!exists(p));
    path_of(p, sizeof p, dir, "reference.tmp.exr");
    CHECK(!exists(p));
    CHECK_CONTAINS(log, "\"povray_orphan_killed\"");
    CHECK_CONTAINS(log, "\"job_id\":\"crashed\"");
    CHECK_CONTAINS(log, "\"povray_killed\":1");
    static const char *const rest[] = {"scene_done.json"};
    remove_tree(dir, rest, 1);
}

static void test_sweep_leaves_others_alone(void) {
    char d_other[400], d_group[400], d_reused[400], d_dead[400], d_bad[400], p[400];
    make_job("not-povray", d_other, sizeof d_other);
    make_job("wrong-group", d_group, sizeof d_group);
    make_job("reused-pid", d_reused, sizeof d_reused);
    make_job("dead-pid", d_dead, sizeof d_dead);
    make_job("bad-file", d_bad, sizeof d_bad);
    /* A process in a group of its own, but not POV-Ray. */
    const char *sleep_argv[] = {"/bin/sleep", "60", NULL};
    pid_t other = start(sleep_argv, true);
    write_pid_file(d_other, other, other, start_of(other));
    /* A POV-Ray in this test's group, where the pid file names a group of its own. */
    const char *pov_argv[] = {povray, NULL};
    pid_t in_group = start(pov_argv, false);
    long in_group_child = child_of(in_group);
    write_pid_file(d_group, in_group, in_group, start_of(in_group));
    /* A POV-Ray of the right group that started at another time: the pid was reused. */
    pid_t reused = start(pov_argv, true);
    write_pid_file(d_reused, reused, reused, start_of(reused) + 1);
    /* A pid that no longer runs (reaped). */
    pid_t dead = start(sleep_argv, true);
    long dead_pid = dead;
    finish(dead);
    write_pid_file(d_dead, dead_pid, dead_pid, 1234);
    path_of(p, sizeof p, d_bad, "povray.pid");
    write_file(p, "12 not-a-number\n");
    char log[16384];
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(sweep_logged(log, sizeof log, &err), &err);
    CHECK(running(other));
    CHECK(running(in_group));
    CHECK(running(reused));
    CHECK(!svc_orphans_is_povray(other, other, 0));
    CHECK(!svc_orphans_is_povray(in_group, in_group, 0));
    CHECK(!svc_orphans_is_povray(reused, reused, start_of(reused) + 1));
    CHECK(!svc_orphans_is_povray(dead_pid, dead_pid, 0));
    const char *dirs[] = {d_other, d_group, d_reused, d_dead, d_bad};
    for (size_t i = 0; i < 5; ++i) {
        path_of(p, sizeof p, dirs[i], "povray.pid");
        CHECK(!exists(p)); /* each removed, acted on or not */
        CHECK_EQ(rmdir(dirs[i]), 0);
    }
    CHECK(strstr(log, "\"povray_orphan_killed\"") == NULL);
    CHECK_CONTAINS(log, "\"povray_pid_file_stale\"");
    CHECK_CONTAINS(log, "\"povray_pid_file_bad\"");
    CHECK_CONTAINS(log, "\"job_id\":\"bad-file\"");
    finish(other);
    finish(in_group);
    if (in_group_child > 0) {
        (void)kill((pid_t)in_group_child, SIGKILL); /* its sleep, reparented */
    }
    (void)kill(-reused, SIGKILL); /* the stand-in and its sleep */
    finish(reused);
}

/* The filter of a queue shared by daemons: only the job named "elsewhere" is in use. */
static bool in_use_elsewhere(void *ctx, const char *job_id) {
    (void)ctx;
    return strcmp(job_id, "elsewhere") == 0;
}

/* A POV-Ray that another daemon on this host runs for a job it holds (shared data
 * folder) is neither killed nor stripped of its pid file and temp files; the folder of
 * a job nobody holds is swept as before. */
static void test_sweep_skips_jobs_in_use(void) {
    char d_live[400], d_dead[400], p[400];
    make_job("elsewhere", d_live, sizeof d_live);
    make_job("crashed2", d_dead, sizeof d_dead);
    const char *argv[] = {povray, NULL};
    pid_t pov = start(argv, true);
    write_pid_file(d_live, pov, pov, start_of(pov));
    path_of(p, sizeof p, d_live, "reference.tmp.exr");
    write_file(p, "being written");
    pid_t orphan = start(argv, true);
    write_pid_file(d_dead, orphan, orphan, start_of(orphan));
    svc_job_filter filter = {.in_use = in_use_elsewhere, .ctx = NULL, .min_age_seconds = 0};
    char log[8192];
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(sweep_filtered(&filter, log, sizeof log, &err), &err);
    CHECK(running(pov));
    CHECK(!running(orphan));
    path_of(p, sizeof p, d_live, "povray.pid");
    CHECK(exists(p));
    path_of(p, sizeof p, d_live, "reference.tmp.exr");
    CHECK(exists(p));
    CHECK(strstr(log, "\"job_id\":\"elsewhere\"") == NULL);
    CHECK_CONTAINS(log, "\"job_id\":\"crashed2\"");
    (void)kill(-pov, SIGKILL);
    finish(pov);
    finish(orphan);
    static const char *const live_files[] = {"povray.pid", "reference.tmp.exr"};
    remove_tree(d_live, live_files, 2);
    CHECK_EQ(rmdir(d_dead), 0);
}

/* A later attempt runs in DATA/jobs/ID/attempt-N (svc_job_run_dir): a POV-Ray that
 * outlived a crash there is killed and its temp files removed too; a folder that is not
 * an attempt's is left alone. */
static void test_sweep_attempt_folders(void) {
    char top[400], run[400], other[400], p[400];
    make_job("rerun", top, sizeof top);
    path_of(run, sizeof run, top, "attempt-2");
    CHECK_EQ(mkdir(run, 0700), 0);
    path_of(other, sizeof other, top, "attempt-x");
    CHECK_EQ(mkdir(other, 0700), 0);
    const char *argv[] = {povray, NULL};
    pid_t pov = start(argv, true);
    write_pid_file(run, pov, pov, start_of(pov));
    path_of(p, sizeof p, run, "image.tmp.exr");
    write_file(p, "half");
    path_of(p, sizeof p, other, "keep.tmp");
    write_file(p, "not a run folder");
    char log[8192];
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(sweep_logged(log, sizeof log, &err), &err);
    CHECK(!running(pov));
    finish(pov);
    path_of(p, sizeof p, run, "povray.pid");
    CHECK(!exists(p));
    path_of(p, sizeof p, run, "image.tmp.exr");
    CHECK(!exists(p));
    path_of(p, sizeof p, other, "keep.tmp");
    CHECK(exists(p));
    CHECK_CONTAINS(log, "\"job_id\":\"rerun\"");
    static const char *const kept[] = {"keep.tmp"};
    remove_tree(other, kept, 1);
    CHECK_EQ(rmdir(run), 0);
    CHECK_EQ(rmdir(top), 0);
}

int main(int argc, char **argv) {
    snprintf(root, sizeof root, "/tmp/bo_orphans_XXXXXX");
    if (mkdtemp(root) == NULL) {
        fprintf(stderr, "mkdtemp: %s\n", strerror(errno));
        return 1;
    }
    char bin[300];
    path_of(jobs, sizeof jobs, root, "jobs");
    path_of(bin, sizeof bin, root, "bin");
    path_of(povray, sizeof povray, bin, "povray");
    if (mkdir(jobs, 0700) != 0 || mkdir(bin, 0700) != 0) {
        fprintf(stderr, "mkdir in %s: %s\n", root, strerror(errno));
        return 1;
    }
    /* A shell script named povray (its comm), with a child as POV-Ray could have. */
    write_file(povray, "#!/bin/sh\nsleep 60 &\nwait\n");
    CHECK_EQ(chmod(povray, 0700), 0);
    static const bo_test_case cases[] = {
        BO_TEST(test_clean_job_dir), BO_TEST(test_sweep_kills_povray_group),
        BO_TEST(test_sweep_leaves_others_alone), BO_TEST(test_sweep_skips_jobs_in_use),
        BO_TEST(test_sweep_attempt_folders)};
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    CHECK_EQ(remove(povray), 0);
    CHECK_EQ(rmdir(bin), 0);
    CHECK_EQ(rmdir(jobs), 0);
    CHECK_EQ(rmdir(root), 0);
    return rc != 0 || bo_test_failures != 0 ? 1 : 0;
}
