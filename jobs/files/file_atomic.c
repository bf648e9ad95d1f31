/* Temp file, fsync, rename, fsync of the folder (Redis rdbSave / fsyncFileDir). */
#include "file_atomic.h"

#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct job__file_atomic {
    FILE *stream;
    char *path; /* the final name */
    char *tmp;  /* path + ".tmp" */
};

/* BO_ERR_IO "cannot write 'what': op: strerror(e)", with e saved, unless err already
 * holds an error. */
static bo_status io_fail(bo_error *err, const char *what, const char *op, int e) {
    bool fresh = err && err->status == BO_OK;
    bo_status st = bo_error_set(err, BO_ERR_IO, "cannot write '%s': %s: %s", what, op,
                                e ? strerror(e) : "write error");
    if (fresh) {
        err->saved_errno = e;
    }
    return st;
}

static void file_free(job__file_atomic *f) {
    free(f->tmp);
    free(f->path);
    free(f);
}

bo_status job__file_atomic_open(const char *path, job__file_atomic **out, bo_error *err) {
    *out = NULL;
    size_t n = strlen(path);
    job__file_atomic *f = calloc(1, sizeof *f);
    if (f) {
        f->path = malloc(n + 1);
        f->tmp = malloc(n + 5);
    }
    if (!f || !f->path || !f->tmp) {
        if (f) {
            file_free(f);
        }
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the names for '%s'", path);
    }
    memcpy(f->path, path, n + 1);
    (void)snprintf(f->tmp, n + 5, "%s.tmp", path);
    int fd = open(f->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) {
        int e = errno;
        bo_status st = io_fail(err, f->tmp, "open", e);
        file_free(f);
        return st;
    }
    f->stream = fdopen(fd, "wb");
    if (!f->stream) {
        int e = errno;
        (void)close(fd);
        (void)remove(f->tmp);
        bo_status st = io_fail(err, f->tmp, "fdopen", e);
        file_free(f);
        return st;
    }
    *out = f;
    return BO_OK;
}

FILE *job__file_atomic_stream(job__file_atomic *f) {
    return f->stream;
}

/* fsync of the folder holding path, so that the rename itself is durable. Folders that
 * cannot be opened or fsynced at all (EISDIR, EINVAL, EBADF on some systems) are
 * skipped, as Redis does. Returns 0 or an errno value; *op names the failed call. */
static int fsync_parent_dir(const char *path, const char **op) {
    const char *slash = strrchr(path, '/');
    char *dir = NULL;
    if (!slash) {
        dir = malloc(2);
        if (dir) {
            memcpy(dir, ".", 2);
        }
    } else {
        size_t n = slash == path ? 1 : (size_t)(slash - path);
        dir = malloc(n + 1);
        if (dir) {
            memcpy(dir, path, n);
            dir[n] = '\0';
        }
    }
    if (!dir) {
        *op = "allocating the folder name";
        return ENOMEM;
    }
    int rc = 0;
    int fd = open(dir, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        rc = errno == EISDIR ? 0 : errno;
        *op = "open of the folder";
    } else {
        if (fsync(fd) != 0 && errno != EINVAL && errno != EBADF) {
            rc = errno;
            *op = "fsync of the folder";
        }
        if (close(fd) != 0 && rc == 0) {
            rc = errno;
            *op = "close of the folder";
        }
    }
    free(dir);
    return rc;
}

bo_status job__file_atomic_commit(job__file_atomic *f, bo_error *err) {
    const char *op = NULL;
    int e = 0;
    errno = 0;
    if (ferror(f->stream)) {
        op = "write";
        e = errno;
    } else if (fflush(f->stream) != 0) {
        op = "fflush";
        e = errno;
    } else if (fsync(fileno(f->stream)) != 0) {
        op = "fsync";
        e = errno;
    }
    int close_rc = fclose(f->stream); /* closes the descriptor in every case */
    f->stream = NULL;
    if (!op && close_rc != 0) {
        op = "fclose";
        e = errno;
    }
    if (!op && rename(f->tmp, f->path) != 0) {
        op = "rename";
        e = errno;
    }
    bo_status st = BO_OK;
    if (op) {
        st = io_fail(err, strcmp(op, "rename") == 0 ? f->path : f->tmp, op, e);
        (void)remove(f->tmp); /* best effort: the write already failed */
    } else if ((e = fsync_parent_dir(f->path, &op)) != 0) {
        st = io_fail(err, f->path, op, e);
    }
    file_free(f);
    return st;
}

void job__file_atomic_abort(job__file_atomic *f) {
    if (!f) {
        return;
    }
    if (f->stream) {
        (void)fclose(f->stream); /* the content is being thrown away */
        (void)remove(f->tmp);
    }
    file_free(f);
}

bo_status job__file_atomic_publish(const char *tmp, const char *path, bo_error *err) {
    const char *op = NULL;
    int e = 0;
    int fd = open(tmp, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        op = "open";
        e = errno;
    } else {
        if (fsync(fd) != 0) {
            op = "fsync";
            e = errno;
        }
        (void)close(fd); /* read-only: nothing to lose */
    }
    if (!op && rename(tmp, path) != 0) {
        op = "rename";
        e = errno;
    }
    if (op) {
        (void)remove(tmp);
        return io_fail(err, strcmp(op, "rename") == 0 ? path : tmp, op, e);
    }
    if ((e = fsync_parent_dir(path, &op)) != 0) {
        return io_fail(err, path, op, e);
    }
    return BO_OK;
}
