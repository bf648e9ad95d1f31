/* POV-Ray as a child process: fork and execve with an argv, no shell, in a process group
 * of its own that dies with the thread that started it. */
#define _GNU_SOURCE /* pipe2, close_range */
#include "povray_ref.h"

#include "file_atomic.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

void job__povray_options_defaults(job__povray_options *opt) {
    opt->program = "povray";
    struct stat sb;
    opt->include_dir = stat(JOB_POVRAY_INCLUDE_DIR, &sb) == 0 && S_ISDIR(sb.st_mode)
                           ? JOB_POVRAY_INCLUDE_DIR
                           : NULL;
    opt->timeout_seconds = 300.0;
    opt->scratch_dir = NULL;
    opt->pid_file = NULL;
    opt->cancel = NULL;
    opt->user = NULL;
}

bool job__povray_parse_error(const char *text, char *buf, size_t size) {
    buf[0] = '\0';
    for (const char *line = text; line != NULL && *line != '\0';) {
        const char *end = strchr(line, '\n');
        size_t len = end != NULL ? (size_t)(end - line) : strlen(line);
        const char *pe = strstr(line, ": Parse Error:");
        if (strncmp(line, "File '", 6) == 0 && pe != NULL && pe < line + len) {
            snprintf(buf, size, "%.*s", (int)len, line);
            /* A wrapped message continues on the next line, unless that is POV-Ray's
             * own next message. */
            if (end != NULL && end[1] != '\0' && strncmp(end + 1, "Fatal error", 11) != 0 &&
                strncmp(end + 1, "File '", 6) != 0) {
                const char *next = end + 1;
                const char *nend = strchr(next, '\n');
                size_t nlen = nend != NULL ? (size_t)(nend - next) : strlen(next);
                size_t used = strlen(buf);
                if (nlen > 0 && used + 1 < size) {
                    snprintf(buf + used, size - used, " %.*s", (int)nlen, next);
                }
            }
            return true;
        }
        line = end != NULL ? end + 1 : NULL;
    }
    return false;
}

/* The last non-empty line of text, into buf. */
static void last_line(const char *text, char *buf, size_t size) {
    buf[0] = '\0';
    for (const char *line = text; line != NULL && *line != '\0';) {
        const char *end = strchr(line, '\n');
        size_t len = end != NULL ? (size_t)(end - line) : strlen(line);
        if (len > 0) {
            snprintf(buf, size, "%.*s", (int)len, line);
        }
        line = end != NULL ? end + 1 : NULL;
    }
}

static char *slurp(const char *path) {
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    size_t cap = 65536, n = 0;
    char *s = malloc(cap + 1);
    if (s != NULL) {
        n = fread(s, 1, cap, f); /* the start is what holds the first error */
        s[n] = '\0';
    }
    (void)fclose(f); /* read-only: nothing to lose */
    return s;
}

/* An absolute copy of path (relative to the current folder), malloc'd. */
static char *absolute(const char *path) {
    if (path[0] == '/') {
        return strdup(path);
    }
    char cwd[4096];
    if (getcwd(cwd, sizeof cwd) == NULL) {
        return NULL;
    }
    size_t n = strlen(cwd) + strlen(path) + 2;
    char *s = malloc(n);
    if (s != NULL) {
        snprintf(s, n, "%s/%s", cwd, path);
    }
    return s;
}

/* One child run: what to exec, where, and when to give up on it. */
typedef struct child_run {
    const char *const *argv; /* argv[0] is looked up on PATH unless it holds a '/' */
    char **envp;
    const char *dir;         /* working directory */
    const char *stderr_path; /* created (truncated); stdin and stdout are /dev/null */
    double timeout;          /* seconds; <= 0 = none */
    const char *pid_file;    /* NULL = none */
    bool (*cancel)(void *user);
    void *user;
} child_run;

/* The program execvp would run for name, into buf: found on PATH (or its default, as
 * glibc's) unless name holds a '/'. The child may not search PATH itself: between fork
 * and exec only async-signal-safe calls are allowed. */
static bool find_program(const char *name, char *buf, size_t size) {
    if (strchr(name, '/') != NULL) {
        return snprintf(buf, size, "%s", name) < (int)size;
    }
    const char *path = getenv("PATH");
    if (path == NULL) {
        path = "/bin:/usr/bin";
    }
    for (;;) {
        const char *end = strchr(path, ':');
        size_t n = end != NULL ? (size_t)(end - path) : strlen(path);
        struct stat sb;
        int k = snprintf(buf, size, "%.*s/%s", (int)n, n > 0 ? path : ".", name);
        if (k > 0 && (size_t)k < size && stat(buf, &sb) == 0 && S_ISREG(sb.st_mode) &&
            access(buf, X_OK) == 0) {
            return true;
        }
        if (end == NULL) {
            return false;
        }
        path = end + 1;
    }
}

/* Everything the child needs, made before fork: it may then make only async-signal-safe
 * calls (another thread may have held malloc's lock at the fork). */
typedef struct child_prep {
    char path[4096]; /* the program, resolved */
    pid_t parent;
    sigset_t no_signals;
    struct sigaction dfl;
    int report_fd; /* close-on-exec pipe: an exec failure sends its errno here */
    int max_fd;    /* for marking descriptors close-on-exec without close_range */
} child_prep;

/* In the child: fd moved to 3 or above, so that the dup2 onto 0, 1 and 2 cannot
 * overwrite it (the daemon may have been started with one of them closed). */
static int above_stdio(int fd) {
    return fd < 0 || fd > 2 ? fd : fcntl(fd, F_DUPFD, 3);
}

/* In the child: every descriptor from 3 up close-on-exec, so that the daemon's sockets,
 * its database and its listening port do not live on in POV-Ray. */
static void cloexec_all(const child_prep *cp) {
#ifdef CLOSE_RANGE_CLOEXEC
    if (close_range(3, ~0U, CLOSE_RANGE_CLOEXEC) == 0) {
        return;
    }
#endif
    for (int fd = 3; fd <= cp->max_fd; ++fd) { /* before Linux 5.11 */
        (void)fcntl(fd, F_SETFD, FD_CLOEXEC);
    }
}

/* In the child: never returns. Only async-signal-safe calls. */
static void child_exec(const child_run *cr, const child_prep *cp) {
    int e = 0;
    /* Its own group, so that one kill(-pgid) reaches POV-Ray and anything it started.
     * SIGKILL when the thread that forked it exits: that thread waits in run_child until
     * the child is reaped, so it exits first only when the whole daemon dies. */
    if (setpgid(0, 0) != 0 || prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) {
        e = errno;
    } else if (getppid() != cp->parent) {
        _exit(127); /* the daemon died before prctl: no one is left to report to */
    }
    /* The daemon blocks SIGTERM/SIGINT (sigwait) and ignores SIGPIPE; exec keeps both. */
    if (e == 0 && (sigprocmask(SIG_SETMASK, &cp->no_signals, NULL) != 0 ||
                   sigaction(SIGPIPE, &cp->dfl, NULL) != 0)) {
        e = errno;
    }
    int nul = e == 0 ? above_stdio(open("/dev/null", O_RDWR)) : -1;
    int fd = nul >= 0 ? above_stdio(open(cr->stderr_path, O_WRONLY | O_CREAT | O_TRUNC, 0600)) : -1;
    if (e == 0 && (fd < 0 || dup2(nul, 0) < 0 || dup2(nul, 1) < 0 || dup2(fd, 2) < 0 ||
                   chdir(cr->dir) != 0)) {
        e = errno;
    }
    if (e == 0) {
        cloexec_all(cp); /* nul and fd too: 0, 1 and 2 are their copies */
        execve(cp->path, (char *const *)cr->argv, cr->envp);
        e = errno;
    }
    ssize_t w = write(cp->report_fd, &e, sizeof e);
    (void)w; /* the parent then sees exit status 127 anyway */
    _exit(127);
}

/* Kills pid's whole process group. pid must still be unreaped (a zombie at least): until
 * it is reaped, neither its number nor its group's can be reused. */
static void kill_group(pid_t pid) {
    (void)kill(-pid, SIGKILL);
}

/* waitpid until it is not interrupted; 0 or its errno. */
static int reap(pid_t pid, int *status) {
    while (waitpid(pid, status, 0) < 0) {
        if (errno != EINTR) {
            return errno;
        }
    }
    return 0;
}

/* Field 22 of /proc/PID/stat, the process's start time in clock ticks since boot: with
 * the pid it names one process for good, where a pid alone may be reused. 0 when it
 * cannot be read. */
static unsigned long long start_time(pid_t pid) {
    char path[64], buf[1024];
    (void)snprintf(path, sizeof path, "/proc/%ld/stat", (long)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return 0;
    }
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    (void)fclose(f); /* read-only */
    buf[n] = '\0';
    /* The fields after comm (which may hold spaces and ')') start at the last ')':
     * state is field 3, starttime field 22. */
    const char *p = strrchr(buf, ')');
    unsigned long long t = 0;
    if (p == NULL || sscanf(p + 1,
                            " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %*u %*u %*d "
                            "%*d %*d %*d %*d %*d %llu",
                            &t) != 1) {
        return 0;
    }
    return t;
}

/* "PID PGID START\n", written whole (temp, fsync, rename). */
static bo_status write_pid_file(const char *path, pid_t pid, bo_error *err) {
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(path, &f, err);
    if (st == BO_OK) {
        (void)fprintf(job__file_atomic_stream(f), "%ld %ld %llu\n", (long)pid, (long)pid,
                      start_time(pid));
        st = job__file_atomic_commit(f, err); /* checks the stream for write errors */
    }
    return st;
}

static double seconds_since(const struct timespec *t0) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - t0->tv_sec) + 1e-9 * (double)(now.tv_nsec - t0->tv_nsec);
}

/* Waits until the child exits, cancel says so or the timeout passes, polling. On return
 * the child is still unreaped (WNOWAIT), so its pid and group id stay ours. */
static bo_status watch_child(const child_run *cr, pid_t pid, bo_error *err) {
    const char *prog = cr->argv[0];
    struct timespec t0, nap = {0, 5 * 1000 * 1000};
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        siginfo_t info;
        memset(&info, 0, sizeof info);
        if (waitid(P_PID, (id_t)pid, &info, WEXITED | WNOHANG | WNOWAIT) != 0) {
            if (errno != EINTR) {
                return bo_error_set(err, BO_ERR_INTERNAL, "waitid on %s (pid %ld): %s", prog,
                                    (long)pid, strerror(errno));
            }
        } else if (info.si_pid == pid) {
            return BO_OK;
        }
        if (cr->cancel != NULL && cr->cancel(cr->user)) {
            return bo_error_set(err, BO_ERR_CANCELLED, "%s was canceled and killed", prog);
        }
        if (cr->timeout > 0 && seconds_since(&t0) > cr->timeout) {
            return bo_error_set(err, BO_ERR_EXTERNAL, "%s timed out after %g s and was killed",
                                prog, cr->timeout);
        }
        (void)nanosleep(&nap, NULL);
    }
}

/* Forks and execs the child, then waits for it, polling cancel. *status is the child's
 * wait status when BO_OK. */
static bo_status run_child(const child_run *cr, int *status, bo_error *err) {
    const char *prog = cr->argv[0];
    child_prep cp;
    memset(&cp, 0, sizeof cp);
    if (!find_program(prog, cp.path, sizeof cp.path)) {
        return bo_error_set(err, BO_ERR_EXTERNAL, "cannot start %s: not found on PATH", prog);
    }
    cp.parent = getpid();
    sigemptyset(&cp.no_signals);
    cp.dfl.sa_handler = SIG_DFL;
    sigemptyset(&cp.dfl.sa_mask);
    struct rlimit rl;
    cp.max_fd =
        getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY && rl.rlim_cur < 65536
            ? (int)rl.rlim_cur - 1
            : 65535;
    int pfd[2];
    if (pipe2(pfd, O_CLOEXEC) != 0) {
        return bo_error_set(err, BO_ERR_EXTERNAL, "cannot start %s: pipe: %s", prog,
                            strerror(errno));
    }
    cp.report_fd = pfd[1];
    pid_t pid = fork();
    if (pid == 0) {
        child_exec(cr, &cp);
    }
    int fork_errno = errno;
    (void)close(pfd[1]);
    if (pid < 0) {
        (void)close(pfd[0]);
        return bo_error_set(err, BO_ERR_EXTERNAL, "cannot start %s: fork: %s", prog,
                            strerror(fork_errno));
    }
    /* The pipe closes at exec (or at the child's death): after this read the child is in
     * its own group with its parent-death signal set, or it is gone. */
    int child_errno = 0;
    ssize_t got;
    while ((got = read(pfd[0], &child_errno, sizeof child_errno)) < 0 && errno == EINTR) {
    }
    (void)close(pfd[0]);
    if (got == (ssize_t)sizeof child_errno) {
        (void)reap(pid, status);
        return bo_error_set(err, BO_ERR_EXTERNAL, "cannot start %s: %s", prog,
                            strerror(child_errno));
    }
    bo_status st = cr->pid_file != NULL ? write_pid_file(cr->pid_file, pid, err) : BO_OK;
    if (st == BO_OK) {
        st = watch_child(cr, pid, err);
    }
    /* On every path, exited or not: anything POV-Ray left running in its group goes too. */
    kill_group(pid);
    if (cr->pid_file != NULL) {
        (void)remove(cr->pid_file); /* before the reap: the pid it names is still ours */
    }
    int e = reap(pid, status);
    if (e != 0 && st == BO_OK) {
        st = bo_error_set(err, BO_ERR_INTERNAL, "waitpid on %s (pid %ld): %s", prog, (long)pid,
                          strerror(e));
    }
    return st;
}

/* The scratch files: in opt->scratch_dir, or in a fresh /tmp folder (*made_dir then true,
 * tmp its name). The ini is created empty. */
static bo_status make_scratch(const job__povray_options *opt, char tmp[32], bool *made_dir,
                              char *ini, char *errp, size_t size, bo_error *err) {
    *made_dir = false;
    const char *d = opt->scratch_dir;
    if (d == NULL) {
        (void)snprintf(tmp, 32, "/tmp/bvhopt-povray-XXXXXX");
        if (mkdtemp(tmp) == NULL) {
            return bo_error_set(err, BO_ERR_IO, "mkdtemp %s: %s", tmp, strerror(errno));
        }
        *made_dir = true;
        d = tmp;
    }
    /* Absolute: POV-Ray reads POVINI after the chdir to the scene's folder. Named
     * *.tmp.*, so that the start-up sweep of a job folder removes what a crash left. */
    char *abs = absolute(d);
    if (abs == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "povray: cannot make absolute paths");
    }
    int a = snprintf(ini, size, "%s/povray.tmp.ini", abs);
    int b = snprintf(errp, size, "%s/povray.tmp.stderr", abs);
    free(abs);
    if (a < 0 || (size_t)a >= size || b < 0 || (size_t)b >= size) {
        ini[0] = errp[0] = '\0'; /* nothing to remove under a cut-off name */
        return bo_error_set(err, BO_ERR_LIMIT, "povray: scratch folder name too long: %s", d);
    }
    FILE *f = fopen(ini, "w");
    if (f == NULL || fclose(f) != 0) {
        return bo_error_set(err, BO_ERR_IO, "cannot create %s: %s", ini, strerror(errno));
    }
    return BO_OK;
}

bo_status job__povray_render(const char *scene_path, const char *out_exr, uint32_t width,
                             uint32_t height, const job__povray_options *opt, bo_error *err) {
    job__povray_options def;
    if (opt == NULL) {
        job__povray_options_defaults(&def);
        opt = &def;
    }
    bo_status st = BO_OK;
    char tmp[32];
    char ini[4200], errp[4200], a_in[4200], a_out[4200], a_w[32], a_h[32], a_l[4200], env_ini[4300];
    char *scene_abs = absolute(scene_path), *out_abs = absolute(out_exr), *dir = NULL;
    char **envp = NULL;
    char *text = NULL;
    bool made = false;
    ini[0] = errp[0] = '\0';
    if (scene_abs == NULL || out_abs == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "povray: cannot make absolute paths");
        goto done;
    }
    st = make_scratch(opt, tmp, &made, ini, errp, sizeof ini, err);
    if (st != BO_OK) {
        goto done;
    }
    dir = strdup(scene_abs);
    if (dir == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "povray: out of memory");
        goto done;
    }
    char *slash = strrchr(dir, '/');
    *(slash == dir ? slash + 1 : slash) = '\0';
    snprintf(a_in, sizeof a_in, "+I%s", scene_abs + strlen(dir) + (slash == dir ? 0 : 1));
    snprintf(a_out, sizeof a_out, "+O%s", out_abs);
    snprintf(a_w, sizeof a_w, "+W%u", width);
    snprintf(a_h, sizeof a_h, "+H%u", height);
    snprintf(env_ini, sizeof env_ini, "POVINI=%s", ini);
    const char *argv[20];
    int n = 0;
    argv[n++] = opt->program;
    argv[n++] = a_in;
    argv[n++] = a_out;
    argv[n++] = "+FE";
    argv[n++] = a_w;
    argv[n++] = a_h;
    argv[n++] = "-A";
    argv[n++] = "+Q9";
    argv[n++] = "-UA";
    argv[n++] = "-D";
    argv[n++] = "+WT1";
    if (opt->include_dir != NULL) {
        snprintf(a_l, sizeof a_l, "+L%s", opt->include_dir);
        argv[n++] = a_l;
    }
    argv[n++] = "-GR";
    argv[n++] = "-GS";
    argv[n] = NULL;
    /* The environment, with our POVINI instead of any inherited one. */
    size_t ne = 0;
    while (environ[ne] != NULL) {
        ne++;
    }
    envp = malloc((ne + 2) * sizeof *envp);
    if (envp == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "povray: out of memory");
        goto done;
    }
    size_t k = 0;
    for (size_t i = 0; i < ne; ++i) {
        if (strncmp(environ[i], "POVINI=", 7) != 0) {
            envp[k++] = environ[i];
        }
    }
    envp[k++] = env_ini;
    envp[k] = NULL;
    (void)remove(out_abs);
    int status = 0;
    child_run cr = {.argv = argv,
                    .envp = envp,
                    .dir = dir,
                    .stderr_path = errp,
                    .timeout = opt->timeout_seconds,
                    .pid_file = opt->pid_file,
                    .cancel = opt->cancel,
                    .user = opt->user};
    st = run_child(&cr, &status, err);
    if (st != BO_OK) {
        goto done;
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        text = slurp(errp);
        char msg[400];
        if (text == NULL || !job__povray_parse_error(text, msg, sizeof msg)) {
            last_line(text != NULL ? text : "", msg, sizeof msg);
        }
        if (WIFEXITED(status) && WEXITSTATUS(status) == 127 && msg[0] == '\0') {
            snprintf(msg, sizeof msg, "cannot run %s", opt->program);
        }
        st = bo_error_set(err, BO_ERR_EXTERNAL, "povray on %s failed (%s %d): %s", scene_path,
                          WIFEXITED(status) ? "exit status" : "signal",
                          WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status), msg);
        goto done;
    }
    struct stat sb;
    if (stat(out_abs, &sb) != 0) {
        st = bo_error_set(err, BO_ERR_EXTERNAL, "povray on %s wrote no image %s", scene_path,
                          out_abs);
    }
done:
    free(text);
    free(envp);
    if (ini[0] != '\0') {
        (void)remove(ini);
    }
    if (errp[0] != '\0') {
        (void)remove(errp);
    }
    if (made) {
        (void)rmdir(tmp);
    }
    free(dir);
    free(out_abs);
    free(scene_abs);
    return st;
}

bo_status job__povray_version(const char *program, char *buf, size_t size, bo_error *err) {
    if (size > 0) {
        buf[0] = '\0';
    }
    char tmp[] = "/tmp/bvhopt-povver-XXXXXX";
    if (mkdtemp(tmp) == NULL) {
        return bo_error_set(err, BO_ERR_IO, "mkdtemp %s: %s", tmp, strerror(errno));
    }
    char errp[64];
    snprintf(errp, sizeof errp, "%s/stderr.txt", tmp);
    const char *argv[] = {program != NULL ? program : "povray", "--version", NULL};
    int status = 0;
    child_run cr = {
        .argv = argv, .envp = environ, .dir = "/", .stderr_path = errp, .timeout = 10.0};
    bo_status st = run_child(&cr, &status, err);
    char *text = st == BO_OK ? slurp(errp) : NULL;
    /* Its banner line, "POV-Ray 3.7.0.10.unofficial", among configuration warnings. */
    const char *line = text != NULL ? strstr(text, "POV-Ray ") : NULL;
    if (st == BO_OK && line == NULL) {
        st = bo_error_set(err, BO_ERR_EXTERNAL, "%s --version printed no version", argv[0]);
    }
    if (st == BO_OK) {
        size_t n = strcspn(line, "\r\n");
        snprintf(buf, size, "%.*s", (int)(n < 200 ? n : 200), line);
    }
    free(text);
    (void)remove(errp);
    (void)rmdir(tmp);
    return st;
}
