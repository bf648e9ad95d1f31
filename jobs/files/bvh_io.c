/* Tree files: a whole-file read and an atomic write around core's bvh_file codec. */
#include "jobs/bvh_io.h"

#include "file_atomic.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

bo_status job_bvh_write_file(const char *path, const bvh_tree *tree, const mesh *m,
                             const bvh_file_meta *meta, bo_error *err) {
    void *buf = NULL;
    size_t len = 0;
    bo_status st = bvh_file_encode(tree, m, meta, &buf, &len, err);
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: ", path);
        return st;
    }
    job__file_atomic *f = NULL;
    st = job__file_atomic_open(path, &f, err);
    if (st == BO_OK) {
        /* A short write sets the stream's error flag, which commit checks first. */
        (void)fwrite(buf, 1, len, job__file_atomic_stream(f));
        st = job__file_atomic_commit(f, err);
    }
    free(buf);
    return st;
}

/* The whole file into a new buffer (*buf malloc'd, caller frees). */
static bo_status read_whole(const char *path, uint8_t **buf, size_t *len, bo_error *err) {
    *buf = NULL;
    *len = 0;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        int e = errno;
        bo_status st = bo_error_set(err, BO_ERR_IO, "cannot open: %s", strerror(e));
        if (err != NULL) {
            err->saved_errno = e;
        }
        return st;
    }
    bo_status st = BO_OK;
    struct stat sb;
    if (fstat(fileno(f), &sb) != 0 || !S_ISREG(sb.st_mode)) {
        st = bo_error_set(err, BO_ERR_IO, "not a regular file");
    } else if ((uint64_t)sb.st_size > JOB_BVH_FILE_MAX_BYTES) {
        st = bo_error_set(err, BO_ERR_LIMIT,
                          "%lld bytes, more than a tree file may have "
                          "(%llu)",
                          (long long)sb.st_size, (unsigned long long)JOB_BVH_FILE_MAX_BYTES);
    } else {
        size_t size = (size_t)sb.st_size;
        *buf = malloc(size ? size : 1);
        if (*buf == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "cannot allocate %zu bytes", size);
        } else {
            *len = fread(*buf, 1, size, f);
            if (ferror(f)) {
                st = bo_error_set(err, BO_ERR_IO, "read error: %s", strerror(errno));
            }
            /* A file that shrank under us reads short: the decoder says "truncated". */
        }
    }
    (void)fclose(f); /* read-only: nothing to lose */
    if (st != BO_OK) {
        free(*buf);
        *buf = NULL;
        *len = 0;
    }
    return st;
}

bo_status job_bvh_read_file(const char *path, const mesh *m, bvh_tree **out, bvh_file_info *info,
                            bo_error *err) {
    *out = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    bo_status st = read_whole(path, &buf, &len, err);
    if (st == BO_OK) {
        st = bvh_file_decode(buf, len, m, out, info, err);
    }
    free(buf);
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: ", path);
    }
    return st;
}

bo_status job_bvh_read_file_info(const char *path, bvh_file_info *info, bo_error *err) {
    uint8_t *buf = NULL;
    size_t len = 0;
    bo_status st = read_whole(path, &buf, &len, err);
    if (st == BO_OK) {
        st = bvh_file_read_info(buf, len, info, err);
    }
    free(buf);
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: ", path);
    }
    return st;
}
