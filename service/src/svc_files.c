/* File chores of the daemon. Every failure names the path and the errno text. */
#include "svc_files.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

bo_status svc_path_join(char *buf, size_t size, const char *a, const char *b, bo_error *err) {
    int n = snprintf(buf, size, "%s/%s", a, b);
    if (n < 0 || (size_t)n >= size) {
        buf[0] = '\0';
        return bo_error_set(err, BO_ERR_LIMIT, "path too long: %s/%s", a, b);
    }
    return BO_OK;
}

bo_status svc_mkdir(const char *path, bo_error *err) {
    if (mkdir(path, 0755) == 0) {
        return BO_OK;
    }
    int e = errno;
    struct stat st;
    if (e == EEXIST && stat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
        return BO_OK;
    }
    return bo_error_set(err, BO_ERR_IO, "mkdir %s: %s", path, strerror(e));
}

static bo_status fsync_dir_of(const char *path, bo_error *err) {
    char dir[4096];
    const char *slash = strrchr(path, '/');
    size_t n = slash ? (size_t)(slash - path) : 1;
    if (n >= sizeof dir) {
        return bo_error_set(err, BO_ERR_LIMIT, "path too long: %s", path);
    }
    memcpy(dir, slash ? path : ".", n);
    dir[n] = '\0';
    int fd = open(dir[0] ? dir : "/", O_RDONLY | O_DIRECTORY);
    if (fd < 0) {
        int e = errno;
        return bo_error_set(err, BO_ERR_IO, "open %s: %s", dir, strerror(e));
    }
    int rc = fsync(fd);
    int e = errno;
    close(fd);
    if (rc != 0) {
        return bo_error_set(err, BO_ERR_IO, "fsync %s: %s", dir, strerror(e));
    }
    return BO_OK;
}

static bo_status write_all(int fd, const char *path, const char *p, size_t n, bo_error *err) {
    while (n > 0) {
        ssize_t k = write(fd, p, n);
        if (k < 0 && errno == EINTR) {
            continue;
        }
        if (k < 0) {
            int e = errno;
            return bo_error_set(err, BO_ERR_IO, "write %s: %s", path, strerror(e));
        }
        p += k;
        n -= (size_t)k;
    }
    return BO_OK;
}

bo_status svc_write_atomic(const char *path, const void *data, size_t n, bo_error *err) {
    char tmp[4096];
    int k = snprintf(tmp, sizeof tmp, "%s.tmp", path);
    if (k < 0 || (size_t)k >= sizeof tmp) {
        return bo_error_set(err, BO_ERR_LIMIT, "path too long: %s", path);
    }
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        int e = errno;
        return bo_error_set(err, BO_ERR_IO, "open %s: %s", tmp, strerror(e));
    }
    bo_status st = write_all(fd, tmp, data, n, err);
    if (st == BO_OK && fsync(fd) != 0) {
        int e = errno;
        st = bo_error_set(err, BO_ERR_IO, "fsync %s: %s", tmp, strerror(e));
    }
    if (close(fd) != 0 && st == BO_OK) {
        int e = errno;
        st = bo_error_set(err, BO_ERR_IO, "close %s: %s", tmp, strerror(e));
    }
    if (st == BO_OK && rename(tmp, path) != 0) {
        int e = errno;
        st = bo_error_set(err, BO_ERR_IO, "rename %s: %s", tmp, strerror(e));
    }
    if (st != BO_OK) {
        (void)unlink(tmp);
        return st;
    }
    return fsync_dir_of(path, err);
}

static bool ends_with_tmp(const char *name) {
    size_t n = strlen(name);
    return n > 4 && strcmp(name + n - 4, ".tmp") == 0;
}

/* Removes the matching files of one folder (all of them when all is set) that are at
 * least min_age seconds old. */
static void clean_dir(const char *dir, bool all, long min_age, size_t *n_removed) {
    time_t now = time(NULL);
    DIR *d = opendir(dir);
    if (d == NULL) {
        return;
    }
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        char path[4096];
        if (e->d_name[0] == '.' || !(all || ends_with_tmp(e->d_name)) ||
            svc_path_join(path, sizeof path, dir, e->d_name, NULL) != BO_OK) {
            continue;
        }
        struct stat st;
        if (lstat(path, &st) == 0 && S_ISREG(st.st_mode) &&
            (min_age <= 0 || now - st.st_mtime >= min_age) && unlink(path) == 0) {
            (*n_removed)++;
        }
    }
    closedir(d);
}

bo_status svc_job_run_dir(char *buf, size_t size, const char *jobs_root, const char *job_id,
                          int attempt, bo_error *err) {
    bo_status st = svc_path_join(buf, size, jobs_root, job_id, err);
    if (st == BO_OK && attempt > 1) {
        char name[32];
        (void)snprintf(name, sizeof name, "attempt-%d", attempt);
        char top[4096];
        (void)snprintf(top, sizeof top, "%s", buf);
        st = svc_mkdir(top, err);
        if (st == BO_OK) {
            st = svc_path_join(buf, size, top, name, err);
        }
    }
    return st;
}

bool svc_is_attempt_dir(const char *name) {
    if (strncmp(name, "attempt-", 8) != 0 || name[8] == '\0') {
        return false;
    }
    for (const char *p = name + 8; *p; ++p) {
        if (*p < '0' || *p > '9') {
            return false;
        }
    }
    return true;
}

void svc_for_each_run_dir(const char *job_dir, void (*fn)(const char *run_dir, void *ctx),
                          void *ctx) {
    fn(job_dir, ctx);
    DIR *d = opendir(job_dir);
    if (d == NULL) {
        return;
    }
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        char path[4096];
        if (svc_is_attempt_dir(e->d_name) &&
            svc_path_join(path, sizeof path, job_dir, e->d_name, NULL) == BO_OK) {
            fn(path, ctx);
        }
    }
    closedir(d);
}

typedef struct clean_ctx {
    long min_age;
    size_t *n_removed;
} clean_ctx;

static void clean_run_dir(const char *run_dir, void *ctx) {
    clean_ctx *c = ctx;
    clean_dir(run_dir, false, c->min_age, c->n_removed);
}

bo_status svc_remove_stale_tmp(const char *jobs_root, const char *uploads,
                               const svc_job_filter *filter, size_t *n_removed, bo_error *err) {
    long min_age = filter ? filter->min_age_seconds : 0;
    size_t n = 0;
    DIR *d = opendir(jobs_root);
    if (d == NULL) {
        int e = errno;
        return bo_error_set(err, BO_ERR_IO, "opendir %s: %s", jobs_root, strerror(e));
    }
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        char path[4096];
        if (e->d_name[0] != '.' && !(filter && filter->in_use(filter->ctx, e->d_name)) &&
            svc_path_join(path, sizeof path, jobs_root, e->d_name, NULL) == BO_OK) {
            clean_ctx c = {.min_age = min_age, .n_removed = &n};
            svc_for_each_run_dir(path, clean_run_dir, &c);
        }
    }
    closedir(d);
    clean_dir(uploads, true, min_age, &n);
    if (n_removed) {
        *n_removed = n;
    }
    return BO_OK;
}

bo_status svc_read_file(const char *path, size_t max, char **out, size_t *n, bo_error *err) {
    *out = NULL;
    *n = 0;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        int e = errno;
        return bo_error_set(err, e == ENOENT ? BO_ERR_NOT_FOUND : BO_ERR_IO, "open %s: %s", path,
                            strerror(e));
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || st.st_size < 0 || (uint64_t)st.st_size > max) {
        close(fd);
        return bo_error_set(err, BO_ERR_LIMIT, "%s: missing or larger than %zu bytes", path, max);
    }
    size_t size = (size_t)st.st_size;
    char *buf = malloc(size + 1);
    if (buf == NULL) {
        close(fd);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for %s", path);
    }
    size_t got = 0;
    bo_status status = BO_OK;
    while (status == BO_OK && got < size) {
        ssize_t k = read(fd, buf + got, size - got);
        if (k < 0 && errno == EINTR) {
            continue;
        }
        if (k <= 0) {
            int e = errno;
            status =
                bo_error_set(err, BO_ERR_IO, "read %s: %s", path, k == 0 ? "short" : strerror(e));
        } else {
            got += (size_t)k;
        }
    }
    close(fd);
    if (status != BO_OK) {
        free(buf);
        return status;
    }
    buf[got] = '\0';
    *out = buf;
    *n = got;
    return BO_OK;
}
