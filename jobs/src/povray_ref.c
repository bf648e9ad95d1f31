/* POV-Ray as a child process: posix_spawn with an argv, no shell. */
#define _GNU_SOURCE /* posix_spawn_file_actions_addchdir_np (glibc >= 2.29) */
#include "povray_ref.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 29))
#define HAVE_ADDCHDIR 1
#else
#define HAVE_ADDCHDIR 0
#endif

void job__povray_options_defaults(job__povray_options *opt) {
    opt->program = "povray";
    struct stat sb;
    opt->include_dir = stat(JOB_POVRAY_INCLUDE_DIR, &sb) == 0 && S_ISDIR(sb.st_mode)
                           ? JOB_POVRAY_INCLUDE_DIR
                           : NULL;
    opt->timeout_seconds = 300.0;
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

static bo_status spawn_wait(const char *const *argv, char **envp, const char *dir,
                            const char *stderr_path, double timeout, int *status, bo_error *err) {
    pid_t pid;
    int rc;
#if HAVE_ADDCHDIR
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, stderr_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_addchdir_np(&fa, dir);
    rc = posix_spawnp(&pid, argv[0], &fa, NULL, (char *const *)argv, envp);
    posix_spawn_file_actions_destroy(&fa);
#else
    pid = fork();
    rc = pid < 0 ? errno : 0;
    if (pid == 0) {
        int fd = open(stderr_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
        int nul = open("/dev/null", O_RDWR);
        if (fd < 0 || nul < 0 || dup2(nul, 0) < 0 || dup2(nul, 1) < 0 || dup2(fd, 2) < 0 ||
            chdir(dir) != 0) {
            _exit(127);
        }
        environ = envp;
        execvp(argv[0], (char *const *)argv);
        _exit(127);
    }
#endif
    if (rc != 0) {
        errno = rc;
        return bo_error_set(err, BO_ERR_EXTERNAL, "cannot start %s: %s", argv[0], strerror(rc));
    }
    struct timespec t0, now, nap = {0, 5 * 1000 * 1000};
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        pid_t w = waitpid(pid, status, WNOHANG);
        if (w == pid) {
            return BO_OK;
        }
        if (w < 0 && errno != EINTR) {
            return bo_error_set(err, BO_ERR_EXTERNAL, "waitpid on %s: %s", argv[0],
                                strerror(errno));
        }
        clock_gettime(CLOCK_MONOTONIC, &now);
        double el = (double)(now.tv_sec - t0.tv_sec) + 1e-9 * (double)(now.tv_nsec - t0.tv_nsec);
        if (el > timeout) {
            kill(pid, SIGKILL);
            while (waitpid(pid, status, 0) < 0 && errno == EINTR) {
            }
            return bo_error_set(err, BO_ERR_EXTERNAL, "%s timed out after %.0f s and was killed",
                                argv[0], timeout);
        }
        nanosleep(&nap, NULL);
    }
}

bo_status job__povray_render(const char *scene_path, const char *out_exr, uint32_t width,
                             uint32_t height, const job__povray_options *opt, bo_error *err) {
    job__povray_options def;
    if (opt == NULL) {
        job__povray_options_defaults(&def);
        opt = &def;
    }
    bo_status st = BO_OK;
    char tmp[] = "/tmp/bvhopt-povray-XXXXXX";
    char ini[64], errp[64], a_in[4200], a_out[4200], a_w[32], a_h[32], a_l[4200], env_ini[80];
    char *scene_abs = absolute(scene_path), *out_abs = absolute(out_exr), *dir = NULL;
    char **envp = NULL;
    char *text = NULL;
    bool made = false;
    if (scene_abs == NULL || out_abs == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "povray: cannot make absolute paths");
        goto done;
    }
    if (mkdtemp(tmp) == NULL) {
        st = bo_error_set(err, BO_ERR_IO, "mkdtemp %s: %s", tmp, strerror(errno));
        goto done;
    }
    made = true;
    snprintf(ini, sizeof ini, "%s/povray.ini", tmp);
    snprintf(errp, sizeof errp, "%s/stderr.txt", tmp);
    FILE *f = fopen(ini, "w");
    if (f == NULL || fclose(f) != 0) {
        st = bo_error_set(err, BO_ERR_IO, "cannot create %s: %s", ini, strerror(errno));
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
    st = spawn_wait(argv, envp, dir, errp, opt->timeout_seconds, &status, err);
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
    if (made) {
        (void)remove(ini);
        (void)remove(errp);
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
    bo_status st = spawn_wait(argv, environ, "/", errp, 10.0, &status, err);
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
