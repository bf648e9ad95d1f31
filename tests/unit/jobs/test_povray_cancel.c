/* POV-Ray never outlives its run (jobs/povray/povray_ref.c), white-box, with stand-in
 * "povray" shell scripts that need no POV-Ray:
 *   1. a cancel kills the whole process group (the script and the sleep it started), the
 *      render fails with BO_ERR_CANCELLED; while it ran, the child led its own group and
 *      the pid file held "PID PGID START" naming it; afterwards no pid file, no scratch
 *      file, no image;
 *   2. the timeout does the same with BO_ERR_EXTERNAL "timed out";
 *   3. a program that cannot be exec'd (no #! line: ENOEXEC), one not on PATH and a scene
 *      folder that does not exist each fail with BO_ERR_EXTERNAL "cannot start", the
 *      reason in the message, leaving no pid file behind;
 *   4. a run that succeeds: the child starts in the scene's folder with POVINI naming an
 *      empty ini in the scratch folder, no signal blocked or ignored (the caller blocks
 *      SIGTERM and ignores SIGPIPE, as bvhoptd does), stdin on /dev/null and none of the
 *      caller's other descriptors; the pid file and the scratch files are gone after;
 *   5. a crash: a process whose worker thread runs the render gets SIGKILL; its POV-Ray
 *      child dies with it (PR_SET_PDEATHSIG) within 2 s, and its pid file stays for the
 *      start-up sweep. */
#include "check.h"
#include "proc_stat.h"
#include "povray_ref.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* A descriptor the caller holds without close-on-exec: the child must not get it. */
#define LEAK_FD 57

static char dir[256];                    /* this run's folder */
static char scene[512], scratch[512];    /* scene/s.pov, scratch/ */
static char pid_file[512], out_exr[512]; /* job/povray.pid, job/reference.tmp.exr */
static char hang_sh[512], ok_sh[512];    /* the stand-ins */
static char child_pid_path[512], grand_pid_path[512], info_path[512];

static void write_file(const char *path, const char *text, mode_t mode) {
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f != NULL) {
        fputs(text, f);
        CHECK_EQ(fclose(f), 0);
    }
    CHECK_EQ(chmod(path, mode), 0);
}

static bool exists(const char *path) {
    struct stat sb;
    return stat(path, &sb) == 0;
}

static void sleep_ms(long ms) {
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The number a stand-in wrote to path (0 when there is none). */
static long read_long(const char *path) {
    FILE *f = fopen(path, "r");
    long v = 0;
    if (f != NULL) {
        if (fscanf(f, "%ld", &v) != 1) {
            v = 0;
        }
        (void)fclose(f);
    }
    return v;
}

/* Whether pid still runs (a zombie does not: init may be slow to reap it). */
static bool running(long pid) {
    char state = '?';
    long pgrp = 0;
    return pid > 0 && bo_proc_state(pid, &state, &pgrp, NULL) && state != 'Z' && state != 'X';
}

/* Waits up to ms for pid to stop running; true when it did. */
static bool gone_within(long pid, long ms) {
    for (long t = 0; running(pid); t += 10) {
        if (t >= ms) {
            return false;
        }
        sleep_ms(10);
    }
    return true;
}

static void remove_markers(void) {
    remove(child_pid_path);
    remove(grand_pid_path);
    remove(info_path);
}

/* No pid file, no scratch file, no image: what every return must leave. */
static void check_clean(void) {
    CHECK(!exists(pid_file));
    char p[600];
    snprintf(p, sizeof p, "%s/povray.tmp.ini", scratch);
    CHECK(!exists(p));
    snprintf(p, sizeof p, "%s/povray.tmp.stderr", scratch);
    CHECK(!exists(p));
}

static void options(job__povray_options *opt, const char *program) {
    job__povray_options_defaults(opt);
    opt->program = program;
    opt->scratch_dir = scratch;
    opt->pid_file = pid_file;
    opt->timeout_seconds = 30.0;
}

/* What the cancel callback saw while the stand-in ran. */
typedef struct watch {
    double t_cancel;
    long child, grand;
    bool child_leads_group, grand_in_group, pid_file_ok;
    char pid_text[128];
} watch;

/* Once the stand-in and its sleep are up: records what runs, then asks for the cancel.
 * Gives up (cancels, with child 0) after 10 s. */
static bool cancel_when_running(void *user) {
    watch *w = user;
    static double t0;
    if (t0 == 0) {
        t0 = now_s();
    }
    w->child = read_long(child_pid_path);
    w->grand = read_long(grand_pid_path);
    if (w->child == 0 || w->grand == 0) {
        if (now_s() - t0 > 10.0) {
            t0 = 0;
            return true;
        }
        return false;
    }
    t0 = 0;
    char state = '?';
    long pgrp = 0;
    unsigned long long start = 0;
    w->child_leads_group = bo_proc_state(w->child, &state, &pgrp, &start) && pgrp == w->child;
    long gpgrp = 0;
    w->grand_in_group = bo_proc_state(w->grand, &state, &gpgrp, NULL) && gpgrp == w->child;
    FILE *f = fopen(pid_file, "r");
    long pid = 0, pgid = 0;
    unsigned long long pstart = 0;
    if (f != NULL) {
        size_t n = fread(w->pid_text, 1, sizeof w->pid_text - 1, f);
        w->pid_text[n] = '\0';
        (void)fclose(f);
        char tail = '\0';
        w->pid_file_ok = sscanf(w->pid_text, "%ld %ld %llu %c", &pid, &pgid, &pstart, &tail) == 3 &&
                         pid == w->child && pgid == w->child && pstart == start && start != 0;
    }
    w->t_cancel = now_s();
    return true;
}

static void test_cancel_kills_group(void) {
    remove_markers();
    job__povray_options opt;
    options(&opt, hang_sh);
    watch w;
    memset(&w, 0, sizeof w);
    opt.cancel = cancel_when_running;
    opt.user = &w;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job__povray_render(scene, out_exr, 8, 8, &opt, &err), BO_ERR_CANCELLED);
    double t_back = now_s();
    CHECK_CONTAINS(err.message, "canceled");
    CHECK(w.child > 0 && w.grand > 0);
    CHECK(w.child_leads_group);
    CHECK(w.grand_in_group);
    if (!w.pid_file_ok) {
        fprintf(stderr, "pid file held \"%s\", child %ld\n", w.pid_text, w.child);
    }
    CHECK(w.pid_file_ok);
    CHECK(t_back - w.t_cancel < 1.0);
    CHECK(!running(w.child)); /* reaped before the return */
    CHECK(gone_within(w.grand, 2000));
    CHECK(!exists(out_exr));
    check_clean();
}

static void test_timeout_kills_group(void) {
    remove_markers();
    job__povray_options opt;
    options(&opt, hang_sh);
    opt.timeout_seconds = 0.5;
    bo_error err;
    bo_error_clear(&err);
    double t0 = now_s();
    CHECK_EQ(job__povray_render(scene, out_exr, 8, 8, &opt, &err), BO_ERR_EXTERNAL);
    double took = now_s() - t0;
    CHECK_CONTAINS(err.message, "timed out after 0.5 s");
    CHECK(took >= 0.5 && took < 5.0);
    long child = read_long(child_pid_path), grand = read_long(grand_pid_path);
    CHECK(child > 0 && grand > 0); /* the stand-in was up before the timeout */
    CHECK(!running(child));
    CHECK(gone_within(grand, 2000));
    check_clean();
}

static void expect_cannot_start(const char *program, const char *scene_path, const char *why) {
    job__povray_options opt;
    options(&opt, program);
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job__povray_render(scene_path, out_exr, 8, 8, &opt, &err), BO_ERR_EXTERNAL);
    CHECK_CONTAINS(err.message, "cannot start");
    CHECK_CONTAINS(err.message, why);
    check_clean();
}

static void test_exec_failures(void) {
    char noexec[600];
    snprintf(noexec, sizeof noexec, "%s/no_shebang", dir);
    write_file(noexec, "echo this is not an executable format\n", 0700);
    expect_cannot_start(noexec, scene, strerror(ENOEXEC));
    expect_cannot_start("bvhopt-no-such-povray", scene, "not found on PATH");
    char missing[600];
    snprintf(missing, sizeof missing, "%s/no_such_folder/s.pov", dir);
    expect_cannot_start(ok_sh, missing, strerror(ENOENT)); /* chdir in the child */
    remove(noexec);
}

/* The value of "key value" in the stand-in's info file, into buf ("" when absent). */
static void info_value(const char *text, const char *key, char *buf, size_t size) {
    buf[0] = '\0';
    size_t k = strlen(key);
    for (const char *line = text; line != NULL && *line != '\0';) {
        const char *end = strchr(line, '\n');
        size_t len = end != NULL ? (size_t)(end - line) : strlen(line);
        if (len > k && strncmp(line, key, k) == 0 && line[k] == ' ') {
            snprintf(buf, size, "%.*s", (int)(len - k - 1), line + k + 1);
            return;
        }
        line = end != NULL ? end + 1 : NULL;
    }
}

static void test_success_environment(void) {
    remove_markers();
    /* As bvhoptd: SIGTERM blocked (sigwait), SIGPIPE ignored, descriptors of its own. */
    sigset_t term, old;
    sigemptyset(&term);
    sigaddset(&term, SIGTERM);
    CHECK_EQ(pthread_sigmask(SIG_BLOCK, &term, &old), 0);
    struct sigaction ign, old_pipe;
    memset(&ign, 0, sizeof ign);
    ign.sa_handler = SIG_IGN;
    CHECK_EQ(sigaction(SIGPIPE, &ign, &old_pipe), 0);
    CHECK_EQ(dup2(2, LEAK_FD), LEAK_FD); /* dup2 clears close-on-exec */
    job__povray_options opt;
    options(&opt, ok_sh);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job__povray_render(scene, out_exr, 8, 8, &opt, &err), &err);
    CHECK_EQ(close(LEAK_FD), 0);
    CHECK_EQ(sigaction(SIGPIPE, &old_pipe, NULL), 0);
    CHECK_EQ(pthread_sigmask(SIG_SETMASK, &old, NULL), 0);
    CHECK(exists(out_exr));
    remove(out_exr);
    check_clean();
    char text[4096] = "";
    FILE *f = fopen(info_path, "r");
    CHECK(f != NULL);
    if (f != NULL) {
        size_t n = fread(text, 1, sizeof text - 1, f);
        text[n] = '\0';
        (void)fclose(f);
    }
    char v[1024], want[1024];
    info_value(text, "cwd", v, sizeof v);
    snprintf(want, sizeof want, "%s/scene", dir);
    CHECK_STR_EQ(v, want);
    info_value(text, "povini", v, sizeof v);
    snprintf(want, sizeof want, "%s/povray.tmp.ini", scratch);
    CHECK_STR_EQ(v, want);
    info_value(text, "povini_size", v, sizeof v);
    CHECK_STR_EQ(v, "0");
    info_value(text, "SigBlk:", v, sizeof v);
    CHECK_STR_EQ(v, "0000000000000000");
    info_value(text, "SigIgn:", v, sizeof v);
    CHECK_STR_EQ(v, "0000000000000000");
    info_value(text, "stdin", v, sizeof v);
    CHECK_STR_EQ(v, "/dev/null");
    info_value(text, "leak", v, sizeof v);
    CHECK_STR_EQ(v, "no");
    info_value(text, "args", v, sizeof v);
    snprintf(want, sizeof want, "+Is.pov +O%s +FE +W8 +H8", out_exr);
    CHECK(strncmp(v, want, strlen(want)) == 0);
    if (strncmp(v, want, strlen(want)) != 0) {
        fprintf(stderr, "args: %s\nwant: %s ...\n", v, want);
    }
    remove_markers();
}

/* The crashing process's worker thread. */
static void *render_thread(void *arg) {
    (void)arg;
    job__povray_options opt;
    options(&opt, hang_sh);
    job__povray_render(scene, out_exr, 8, 8, &opt, NULL);
    _exit(3); /* not reached: the process is killed first */
}

static void test_crash_kills_child(void) {
    remove_markers();
    pid_t crasher = fork();
    CHECK(crasher >= 0);
    if (crasher == 0) {
        pthread_t t;
        if (pthread_create(&t, NULL, render_thread, NULL) != 0) {
            _exit(2);
        }
        for (;;) {
            pause(); /* the main thread lives on: only the whole process's death counts */
        }
    }
    long child = 0, grand = 0;
    for (int i = 0; i < 1000 && (child == 0 || grand == 0 || !exists(pid_file)); ++i) {
        sleep_ms(10);
        child = read_long(child_pid_path);
        grand = read_long(grand_pid_path);
    }
    CHECK(child > 0 && grand > 0);
    CHECK(exists(pid_file));
    CHECK_EQ(kill(crasher, SIGKILL), 0);
    int status = 0;
    CHECK_EQ(waitpid(crasher, &status, 0), crasher);
    CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    double t0 = now_s();
    CHECK(gone_within(child, 2000));
    fprintf(stderr, "POV-Ray stand-in gone %.3f s after its parent's death\n", now_s() - t0);
    /* The crash leaves the pid file for the start-up sweep (svc_orphans). The sleep the
     * stand-in started survives: the parent-death signal reaches the child alone (POV-Ray
     * starts no process); the sweep's kill of the group is done here by hand. */
    CHECK(exists(pid_file));
    if (child > 0) {
        (void)kill((pid_t)-child, SIGKILL);
    }
    CHECK(gone_within(grand, 2000));
    remove(pid_file);
    remove(out_exr);
    char p[600];
    snprintf(p, sizeof p, "%s/povray.tmp.ini", scratch);
    remove(p);
    snprintf(p, sizeof p, "%s/povray.tmp.stderr", scratch);
    remove(p);
    remove_markers();
}

static bool setup(void) {
    snprintf(dir, sizeof dir, "/tmp/bo_povcancel_XXXXXX");
    if (mkdtemp(dir) == NULL) {
        fprintf(stderr, "mkdtemp: %s\n", strerror(errno));
        return false;
    }
    char p[600];
    static const char *const sub[] = {"scene", "scratch", "job"};
    for (size_t i = 0; i < 3; ++i) {
        snprintf(p, sizeof p, "%s/%s", dir, sub[i]);
        if (mkdir(p, 0700) != 0) {
            fprintf(stderr, "mkdir %s: %s\n", p, strerror(errno));
            return false;
        }
    }
    snprintf(scene, sizeof scene, "%s/scene/s.pov", dir);
    snprintf(scratch, sizeof scratch, "%s/scratch", dir);
    snprintf(pid_file, sizeof pid_file, "%s/job/povray.pid", dir);
    snprintf(out_exr, sizeof out_exr, "%s/job/reference.tmp.exr", dir);
    snprintf(child_pid_path, sizeof child_pid_path, "%s/child.pid", dir);
    snprintf(grand_pid_path, sizeof grand_pid_path, "%s/grand.pid", dir);
    snprintf(info_path, sizeof info_path, "%s/info.txt", dir);
    snprintf(hang_sh, sizeof hang_sh, "%s/hang_povray", dir);
    snprintf(ok_sh, sizeof ok_sh, "%s/ok_povray", dir);
    write_file(scene, "#version 3.7;\n", 0600);
    /* Each marker is written whole (temp, rename), so a reader never sees half. */
    write_file(hang_sh,
               "#!/bin/sh\n"
               "d=$BO_FAKE_DIR\n"
               "sleep 60 &\n"
               "echo $! > \"$d/grand.new\" && mv \"$d/grand.new\" \"$d/grand.pid\"\n"
               "echo $$ > \"$d/child.new\" && mv \"$d/child.new\" \"$d/child.pid\"\n"
               "wait\n",
               0700);
    write_file(
        ok_sh,
        "#!/bin/sh\n"
        "d=$BO_FAKE_DIR\n"
        "{\n"
        "  echo \"cwd $(pwd)\"\n"
        "  echo \"povini $POVINI\"\n"
        "  echo \"povini_size $(wc -c < \"$POVINI\")\"\n"
        "  grep -E '^Sig(Blk|Ign):' /proc/$$/status | tr -d '\\t' | sed 's/:/: /'\n"
        "  echo \"stdin $(readlink /proc/$$/fd/0)\"\n"
        "  if [ -e /proc/$$/fd/$BO_FAKE_FD ]; then echo 'leak yes'; else echo 'leak no'; fi\n"
        "  echo \"args $*\"\n"
        "} > \"$d/info.new\" && mv \"$d/info.new\" \"$d/info.txt\"\n"
        "for a; do case $a in +O*) out=${a#+O} ;; esac; done\n"
        "echo image > \"$out\"\n"
        "echo 'a warning on stderr' >&2\n",
        0700);
    char fd_text[16];
    snprintf(fd_text, sizeof fd_text, "%d", LEAK_FD);
    return setenv("BO_FAKE_DIR", dir, 1) == 0 && setenv("BO_FAKE_FD", fd_text, 1) == 0;
}

static void teardown(void) {
    static const char *const files[] = {"scene/s.pov", "hang_povray", "ok_povray"};
    static const char *const sub[] = {"scene", "scratch", "job"};
    char p[600];
    for (size_t i = 0; i < 3; ++i) {
        snprintf(p, sizeof p, "%s/%s", dir, files[i]);
        CHECK_EQ(remove(p), 0);
    }
    for (size_t i = 0; i < 3; ++i) {
        snprintf(p, sizeof p, "%s/%s", dir, sub[i]);
        if (rmdir(p) != 0) {
            fprintf(stderr, "cannot remove %s: %s (a file left behind)\n", p, strerror(errno));
            ++bo_test_failures;
        }
    }
    if (rmdir(dir) != 0) {
        fprintf(stderr, "cannot remove %s: %s (a file left behind)\n", dir, strerror(errno));
        ++bo_test_failures;
    }
}

int main(int argc, char **argv) {
    if (!setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_cancel_kills_group), BO_TEST(test_timeout_kills_group),
        BO_TEST(test_exec_failures),      BO_TEST(test_success_environment),
        BO_TEST(test_crash_kills_child),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    teardown();
    return rc != 0 || bo_test_failures != 0 ? 1 : 0;
}
