/* Whole-file reads for the importers: probing a plain file, and gunzipping a .gz file
 * into memory with zlib's inflate (not gzread, which would pass non-gzip data through
 * unchanged and hide truncation until gzclose). */
#include "gz_read.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ZLIB_CONST
#include <zlib.h>

/* Sets BO_ERR_IO "PATH: WHAT: strerror" and records saved_errno when this is the first
 * error on err. */
static bo_status set_io_error(bo_error *err, const char *path, const char *what, int saved_errno) {
    bool first = err && err->status == BO_OK;
    bo_error_set(err, BO_ERR_IO, "%s: %s: %s", path, what,
                 saved_errno ? strerror(saved_errno) : "unknown error");
    if (first) {
        err->saved_errno = saved_errno;
    }
    return BO_ERR_IO;
}

/* Checks that f can be read and measures it; leaves f positioned at its start. */
static bo_status stream_size(FILE *f, const char *path, uint64_t *size, bo_error *err) {
    errno = 0;
    int c = getc(f);
    if (c == EOF && ferror(f)) {
        return set_io_error(err, path, "cannot read", errno);
    }
    errno = 0;
    if (fseek(f, 0, SEEK_END) != 0) {
        return set_io_error(err, path, "cannot seek", errno);
    }
    errno = 0;
    long end = ftell(f);
    if (end < 0) {
        return set_io_error(err, path, "cannot measure the size", errno);
    }
    errno = 0;
    if (fseek(f, 0, SEEK_SET) != 0) {
        return set_io_error(err, path, "cannot seek", errno);
    }
    *size = (uint64_t)end;
    return BO_OK;
}

bo_status scene__file_probe(const char *path, uint64_t *size, bo_error *err) {
    *size = 0;
    errno = 0;
    FILE *f = fopen(path, "rb");
    if (!f) {
        return set_io_error(err, path, "cannot open", errno);
    }
    bo_status st = stream_size(f, path, size, err);
    errno = 0;
    if (fclose(f) != 0 && st == BO_OK) {
        st = set_io_error(err, path, "cannot close", errno);
    }
    return st;
}

/* Reads the whole (compressed) file into a new buffer. */
static bo_status read_file_bytes(const char *path, uint64_t max_bytes, unsigned char **data,
                                 size_t *n_bytes, bo_error *err) {
    *data = NULL;
    *n_bytes = 0;
    unsigned char *buf = NULL;
    errno = 0;
    FILE *f = fopen(path, "rb");
    if (!f) {
        return set_io_error(err, path, "cannot open", errno);
    }
    uint64_t size = 0;
    bo_status st = stream_size(f, path, &size, err);
    if (st != BO_OK) {
        goto done;
    }
    if (size > max_bytes) {
        st = bo_error_set(err, BO_ERR_LIMIT,
                          "%s: file is %" PRIu64 " bytes, more than the limit of %" PRIu64 " bytes",
                          path, size, max_bytes);
        goto done;
    }
    if (size > SIZE_MAX - 1) {
        st = bo_error_set(err, BO_ERR_LIMIT, "%s: file too large for memory", path);
        goto done;
    }
    buf = malloc((size_t)size + 1);
    if (!buf) {
        st = bo_error_set(err, BO_ERR_NOMEM, "%s: cannot allocate %" PRIu64 " bytes", path, size);
        goto done;
    }
    errno = 0;
    size_t got = fread(buf, 1, (size_t)size, f);
    if (got != (size_t)size) {
        st = ferror(f) ? set_io_error(err, path, "cannot read", errno)
                       : bo_error_set(err, BO_ERR_IO, "%s: file shrank while being read", path);
        goto done;
    }
    *data = buf;
    *n_bytes = got;
    buf = NULL;
done:
    free(buf);
    errno = 0;
    if (fclose(f) != 0 && st == BO_OK) {
        st = set_io_error(err, path, "cannot close", errno);
        free(*data);
        *data = NULL;
        *n_bytes = 0;
    }
    return st;
}

static size_t min_size(size_t a, size_t b) {
    return a < b ? a : b;
}

/* The inflate loop over all gzip members of in[0, n_in). */
static bo_status inflate_members(z_stream *zs, const char *path, const unsigned char *in,
                                 size_t n_in, uint64_t max_bytes, unsigned char **buf, size_t *len,
                                 bo_error *err) {
    /* The buffer may grow to max_bytes + 1 content bytes (one more than allowed, to
     * notice the overflow) plus the spare NUL. */
    size_t cap_max = max_bytes < SIZE_MAX - 2 ? (size_t)max_bytes + 1 : SIZE_MAX - 2;
    size_t cap = min_size(cap_max, n_in < SIZE_MAX / 4 ? 4 * n_in + 65536 : SIZE_MAX / 4);
    size_t in_pos = 0;
    *len = 0;
    *buf = malloc(cap + 1);
    if (!*buf) {
        return bo_error_set(err, BO_ERR_NOMEM, "%s: cannot allocate %zu bytes", path, cap + 1);
    }
    for (;;) {
        if (*len == cap) {
            size_t new_cap = cap <= cap_max / 2 ? 2 * cap : cap_max;
            unsigned char *grown = new_cap > cap ? realloc(*buf, new_cap + 1) : NULL;
            if (!grown) {
                return bo_error_set(err, BO_ERR_NOMEM, "%s: cannot allocate %zu bytes", path,
                                    new_cap + 1);
            }
            *buf = grown;
            cap = new_cap;
        }
        uInt avail_in = (uInt)min_size(n_in - in_pos, UINT_MAX);
        uInt avail_out = (uInt)min_size(cap - *len, UINT_MAX);
        zs->next_in = in + in_pos;
        zs->avail_in = avail_in;
        zs->next_out = *buf + *len;
        zs->avail_out = avail_out;
        int ret = inflate(zs, Z_NO_FLUSH);
        in_pos += avail_in - zs->avail_in;
        *len += avail_out - zs->avail_out;
        if (*len > max_bytes) {
            return bo_error_set(err, BO_ERR_LIMIT,
                                "%s: decompressed data is more than the limit of %" PRIu64 " bytes",
                                path, max_bytes);
        }
        if (ret == Z_STREAM_END) {
            /* Another member follows only if a gzip header does (gunzip's rule). */
            if (n_in - in_pos >= 2 && in[in_pos] == 0x1f && in[in_pos + 1] == 0x8b) {
                if (inflateReset(zs) != Z_OK) {
                    return bo_error_set(err, BO_ERR_INTERNAL, "%s: inflateReset failed", path);
                }
                continue;
            }
            return BO_OK;
        }
        if (ret == Z_OK || (ret == Z_BUF_ERROR && zs->avail_out == 0)) {
            continue; /* progress was made, or more room is needed */
        }
        if (ret == Z_BUF_ERROR) {
            return bo_error_set(err, BO_ERR_PARSE, "%s: truncated gzip data (%zu bytes read)", path,
                                n_in);
        }
        if (ret == Z_MEM_ERROR) {
            return bo_error_set(err, BO_ERR_NOMEM, "%s: out of memory in inflate", path);
        }
        return bo_error_set(err, BO_ERR_PARSE, "%s: not valid gzip data (%s at byte %zu)", path,
                            zs->msg ? zs->msg : "data error", in_pos);
    }
}

bo_status scene__gz_read_file(const char *path, uint64_t max_bytes, unsigned char **data,
                              size_t *n_bytes, bo_error *err) {
    *data = NULL;
    *n_bytes = 0;
    unsigned char *in = NULL;
    unsigned char *buf = NULL;
    size_t n_in = 0;
    size_t len = 0;
    bool z_ready = false;
    z_stream zs;
    memset(&zs, 0, sizeof zs);

    bo_status st = read_file_bytes(path, max_bytes, &in, &n_in, err);
    if (st != BO_OK) {
        goto done;
    }
    if (n_in == 0) {
        st = bo_error_set(err, BO_ERR_PARSE, "%s: not valid gzip data (empty file)", path);
        goto done;
    }
    int zret = inflateInit2(&zs, 16 + MAX_WBITS); /* 16: gzip wrapper only */
    if (zret != Z_OK) {
        st = bo_error_set(err, zret == Z_MEM_ERROR ? BO_ERR_NOMEM : BO_ERR_INTERNAL,
                          "%s: inflateInit2 failed (%d)", path, zret);
        goto done;
    }
    z_ready = true;
    st = inflate_members(&zs, path, in, n_in, max_bytes, &buf, &len, err);
    if (st != BO_OK) {
        goto done;
    }
    buf[len] = 0;
    *data = buf;
    *n_bytes = len;
    buf = NULL;
done:
    if (z_ready) {
        inflateEnd(&zs);
    }
    free(buf);
    free(in);
    return st;
}
