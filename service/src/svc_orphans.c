/* Start-up after a crash: POV-Ray survivors found through their pid files, and temp
 * files of crashed runs. Linux: processes are read from /proc. */
#include "svc_orphans.h"

#include "svc_files.h"
#include "svc_log.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define PID_FILE_NAME "povray.pid"

/* How long a killed group leader may take to die before the sweep goes on. */
#define DEATH_WAIT_MS 2000

/* Up to size - 1 bytes of a /proc file, NUL-terminated; -1 when it cannot be read. */
static ssize_t read_proc(long pid, const char *what, char *buf, size_t size) {
    char path[64];
    (void)snprintf(path, sizeof path, "/proc/%ld/%s", pid, what);
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        return -1;
    }
    size_t n = 0;
    while (n + 1 < size) {
        ssize_t k = read(fd, buf + n, size - 1 - n);
        if (k < 0 && errno == EINTR) {
            continue;
        }
        if (k <= 0) {
            break;
        }
        n += (size_t)k;
    }
    (void)close(fd); /* read-only */
    buf[n] = '\0';
    return (ssize_t)n;
}

/* What the sweep reads of /proc/PID/stat. */
typedef struct proc_info {
    char comm[64];
    char state;
    long pgrp;
    unsigned long long start; /* field 22: clock ticks after boot */
} proc_info;

/* From /proc/PID/stat: "PID (COMM) STATE PPID PGRP ...". COMM may hold spaces and
 * parentheses, so the fields after it start at the last ')'. */
static bool proc_stat(long pid, proc_info *pi) {
    char buf[1024];
    if (read_proc(pid, "stat", buf, sizeof buf) <= 0) {
        return false;
    }
    char *open_paren = strchr(buf, '(');
    char *close_paren = strrchr(buf, ')');
    long ppid = 0;
    if (open_paren == NULL || close_paren == NULL || close_paren < open_paren ||
        sscanf(close_paren + 1,
               " %c %ld %ld %*d %*d %*d %*u %*u %*u %*u %*u %*u %*u %*d %*d %*d %*d %*d %*d %llu",
               &pi->state, &ppid, &pi->pgrp, &pi->start) != 4) {
        return false;
    }
    (void)snprintf(pi->comm, sizeof pi->comm, "%.*s", (int)(close_paren - open_paren - 1),
                   open_paren + 1);
    return true;
}

static bool alive(long pid) {
    proc_info pi;
    return proc_stat(pid, &pi) && pi.state != 'Z' && pi.state != 'X';
}

bool svc_orphans_is_povray(long pid, long pgid, unsigned long long start) {
    proc_info pi;
    if (pid <= 1 || !proc_stat(pid, &pi) || pi.state == 'Z' || pi.state == 'X' || pi.pgrp != pgid ||
        (start != 0 && pi.start != start)) {
        return false;
    }
    const char *comm = pi.comm;
    if (strstr(comm, "povray") != NULL) {
        return true;
    }
    /* comm is cut at 15 bytes: the program's own name, from argv[0], as well. */
    char cmd[4096];
    if (read_proc(pid, "cmdline", cmd, sizeof cmd) <= 0) {
        return false;
    }
    const char *slash = strrchr(cmd, '/'); /* cmd ends at argv[0]'s NUL */
    return strstr(slash != NULL ? slash + 1 : cmd, "povray") != NULL;
}

static void sleep_ms(long ms) {
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

/* "PID PGID START" (or "PID PGID", START then 0) of a pid file; false (all 0) when it
 * holds anything else. */
static bool parse_pid_file(const char *path, long *pid, long *pgid, unsigned long long *start) {
    *pid = *pgid = 0;
    *start = 0;
    char *text = NULL;
    size_t n = 0;
    if (svc_read_file(path, 256, &text, &n, NULL) != BO_OK) {
        return false;
    }
    char tail = '\0';
    int k = sscanf(text, "%ld %ld %llu %c", pid, pgid, start, &tail);
    free(text);
    if ((k != 2 && k != 3) || *pid <= 1 || *pgid <= 1) {
        *pid = *pgid = 0;
        *start = 0;
        return false;
    }
    return true;
}

/* One job folder's pid file, if any: the survivor killed, the file removed. Returns
 * whether a process was killed. */
static bool sweep_pid_file(const char *job_id, const char *job_dir) {
    char path[4096];
    struct stat sb;
    if (svc_path_join(path, sizeof path, job_dir, PID_FILE_NAME, NULL) != BO_OK ||
        lstat(path, &sb) != 0) {
        return false;
    }
    long pid = 0, pgid = 0;
    unsigned long long start = 0;
    bool killed = false;
    if (!parse_pid_file(path, &pid, &pgid, &start)) {
        svc_log("warn", "povray_pid_file_bad",
                json_pack("{s:s, s:s}", "job_id", job_id, "path", path));
    } else if (svc_orphans_is_povray(pid, pgid, start)) {
        if (kill((pid_t)-pgid, SIGKILL) == 0) {
            killed = true;
            long waited = 0;
            while (alive(pid) && waited < DEATH_WAIT_MS) {
                sleep_ms(10);
                waited += 10;
            }
            svc_log("warn", "povray_orphan_killed",
                    json_pack("{s:s, s:I, s:I, s:b}", "job_id", job_id, "pid", (json_int_t)pid,
                              "pgid", (json_int_t)pgid, "dead", !alive(pid)));
        } else {
            int e = errno;
            svc_log("error", "povray_orphan_not_killed",
                    json_pack("{s:s, s:I, s:I, s:s}", "job_id", job_id, "pid", (json_int_t)pid,
                              "pgid", (json_int_t)pgid, "error", strerror(e)));
        }
    } else if (alive(pid)) {
        /* The pid was reused, or the process left the group: not ours to kill. */
        svc_log("info", "povray_pid_file_stale",
                json_pack("{s:s, s:I, s:s}", "job_id", job_id, "pid", (json_int_t)pid, "reason",
                          "the process running is not POV-Ray of that group"));
    }
    if (unlink(path) != 0 && errno != ENOENT) {
        int e = errno;
        svc_log("error", "povray_pid_file_not_removed",
                json_pack("{s:s, s:s, s:s}", "job_id", job_id, "path", path, "error", strerror(e)));
    }
    return killed;
}

static bool is_temp_name(const char *name) {
    size_t n = strlen(name);
    return (n > 4 && strcmp(name + n - 4, ".tmp") == 0) || strstr(name, ".tmp.") != NULL;
}

bo_status svc_orphans_clean_job_dir(const char *job_dir, size_t *n_removed, bo_error *err) {
    size_t n = 0;
    if (n_removed != NULL) {
        *n_removed = 0;
    }
    DIR *d = opendir(job_dir);
    if (d == NULL) {
        int e = errno;
        return e == ENOENT ? BO_OK
                           : bo_error_set(err, BO_ERR_IO, "opendir %s: %s", job_dir, strerror(e));
    }
    struct dirent *ent;
    while ((ent = readdir(d)) != NULL) {
        char path[4096];
        struct stat sb;
        if (ent->d_name[0] != '.' && is_temp_name(ent->d_name) &&
            svc_path_join(path, sizeof path, job_dir, ent->d_name, NULL) == BO_OK &&
            lstat(path, &sb) == 0 && S_ISREG(sb.st_mode) && unlink(path) == 0) {
            n++;
        }
    }
    (void)closedir(d);
    if (n_removed != NULL) {
        *n_removed = n;
    }
    return BO_OK;
}

typedef struct sweep_ctx {
    const char *job_id;
    size_t n_killed, n_tmp;
} sweep_ctx;

/* One run's folder: its POV-Ray first (a live one may still be writing its temp files),
 * then the temp files. */
static void sweep_run_dir(const char *dir, void *ctx) {
    sweep_ctx *c = ctx;
    c->n_killed += sweep_pid_file(c->job_id, dir) ? 1u : 0u;
    size_t n = 0;
    bo_error cerr;
    bo_error_clear(&cerr);
    if (svc_orphans_clean_job_dir(dir, &n, &cerr) != BO_OK) {
        svc_log("error", "tmp_not_removed", json_pack("{s:s}", "error", cerr.message));
    }
    c->n_tmp += n;
}

bo_status svc_orphans_sweep(const char *jobs_root, const svc_job_filter *filter, bo_error *err) {
    DIR *d = opendir(jobs_root);
    if (d == NULL) {
        int e = errno;
        return bo_error_set(err, BO_ERR_IO, "opendir %s: %s", jobs_root, strerror(e));
    }
    size_t n_killed = 0, n_tmp = 0;
    struct dirent *ent;
    while ((ent = readdir(d)) != NULL) {
        char dir[4096];
        struct stat sb;
        if (ent->d_name[0] == '.' ||
            svc_path_join(dir, sizeof dir, jobs_root, ent->d_name, NULL) != BO_OK ||
            lstat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode) ||
            (filter != NULL && filter->in_use(filter->ctx, ent->d_name))) {
            continue;
        }
        sweep_ctx c = {.job_id = ent->d_name};
        svc_for_each_run_dir(dir, sweep_run_dir, &c);
        n_killed += c.n_killed;
        n_tmp += c.n_tmp;
    }
    (void)closedir(d);
    if (n_killed > 0 || n_tmp > 0) {
        svc_log("info", "orphans_swept",
                json_pack("{s:I, s:I}", "povray_killed", (json_int_t)n_killed, "tmp_removed",
                          (json_int_t)n_tmp));
    }
    return BO_OK;
}
