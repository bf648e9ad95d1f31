/* Extraction of an uploaded tar or tar.gz into a scene folder, with libarchive.
 *
 * Every entry is checked here before libarchive sees it (names, types, the entry count
 * and the unpacked bytes, by the sizes in the headers and again by the bytes copied),
 * and archive_write_disk runs with ARCHIVE_EXTRACT_SECURE_SYMLINKS and _NODOTDOT as a
 * second line. _NOABSOLUTEPATHS cannot be set: libarchive resolves relative names
 * against the process's working folder, so the only thread-safe way to aim it at
 * ROOT/.tmp-x/ is an absolute name, which that flag refuses (absolute entry names are
 * refused here instead). */
#include "jobs/sha256.h"
#include "scene_store_internal.h"

#include <archive.h>
#include <archive_entry.h>
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define DISK_FLAGS (ARCHIVE_EXTRACT_SECURE_SYMLINKS | ARCHIVE_EXTRACT_SECURE_NODOTDOT)

/* The read side: every byte libarchive reads from the upload is hashed on the way. */
typedef struct hashing_reader {
    int fd;
    int read_errno; /* errno of a failed read(2), 0 if none */
    job_sha256 sha;
    uint8_t buf[SCENE_STORE_CHUNK];
} hashing_reader;

typedef struct extract {
    struct archive *in, *out;
    const char *dest;
    const scene_store_limits *lim;
    uint32_t n_entries;
    uint64_t declared; /* sum of the entry sizes in the headers */
    uint64_t copied;   /* bytes actually copied */
    uint64_t allowed;  /* bytes the current entry's header still allows */
    hashing_reader rd;
    char copy[SCENE_STORE_CHUNK];
} extract;

/* Reads once more, retrying on EINTR; hashes what was read. Returns bytes, 0 at end of
 * file, or -1 with errno. */
static ssize_t read_hashed(hashing_reader *r) {
    ssize_t n;
    do {
        n = read(r->fd, r->buf, sizeof r->buf);
    } while (n < 0 && errno == EINTR);
    if (n > 0) {
        job_sha256_update(&r->sha, r->buf, (size_t)n);
    }
    return n;
}

static la_ssize_t reader_read(struct archive *a, void *data, const void **block) {
    hashing_reader *r = data;
    ssize_t n = read_hashed(r);
    if (n < 0) {
        r->read_errno = errno;
        archive_set_error(a, errno, "read(2) of the upload failed: %s", strerror(errno));
        return -1;
    }
    *block = r->buf;
    return (la_ssize_t)n;
}

/* The name as it can be shown in a message: control bytes as \xNN, cut with "...". */
static void quote_name(const char *name, char *out, size_t size) {
    size_t o = 0;
    for (const unsigned char *p = (const unsigned char *)name; *p; ++p) {
        if (o + 8 >= size) {
            memcpy(out + o, "...", 4);
            return;
        }
        if (*p < 0x20 || *p == 0x7f) {
            int w = snprintf(out + o, size - o, "\\x%02x", (unsigned)*p);
            o += w > 0 ? (size_t)w : 0;
        } else {
            out[o++] = (char)*p;
        }
    }
    out[o] = '\0';
}

static const char *text_of(struct archive *a) {
    const char *s = archive_error_string(a);
    return s ? s : "unknown libarchive error";
}

/* A failure of the read side: the upload's bytes are not a readable tar, unless
 * reading the upload file itself failed. */
static bo_status read_fail(extract *x, const char *quoted, bo_error *err) {
    bool fresh = err && err->status == BO_OK;
    int e = archive_errno(x->in);
    bo_status st;
    if (x->rd.read_errno) {
        st = bo_error_set(err, BO_ERR_IO, "cannot read the upload: %s", strerror(x->rd.read_errno));
        e = x->rd.read_errno;
    } else if (e == ENOMEM) {
        st = bo_error_set(err, BO_ERR_NOMEM, "out of memory reading the tar: %s", text_of(x->in));
    } else if (quoted) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "tar entry %" PRIu32 " '%s': %s", x->n_entries,
                          quoted, text_of(x->in));
    } else if (x->n_entries == 0) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG,
                          "tar entry 1: the upload is not a readable tar or tar.gz: %s",
                          text_of(x->in));
    } else {
        st = bo_error_set(err, BO_ERR_INVALID_ARG,
                          "tar entry %" PRIu32 ": cannot read its header: %s", x->n_entries + 1,
                          text_of(x->in));
    }
    if (fresh && e > 0) {
        err->saved_errno = e;
    }
    return st;
}

/* A failure of archive_write_disk: names that clash inside the tar (a file where a
 * folder is needed, or a file over a folder the tar filled: ENOTEMPTY from libarchive's
 * rmdir) are the upload's fault; the rest is I/O. */
static bo_status write_fail(extract *x, const char *quoted, bo_error *err) {
    bool fresh = err && err->status == BO_OK;
    int e = archive_errno(x->out);
    bo_status st = BO_ERR_IO;
    if (e == ENOMEM) {
        st = BO_ERR_NOMEM;
    } else if (e == EEXIST || e == ENOTEMPTY || e == ENOTDIR || e == EISDIR || e == ELOOP ||
               e == ENAMETOOLONG) {
        st = BO_ERR_INVALID_ARG;
    }
    st = bo_error_set(err, st, "tar entry %" PRIu32 " '%s': cannot extract: %s", x->n_entries,
                      quoted, text_of(x->out));
    if (fresh && e > 0) {
        err->saved_errno = e;
    }
    return st;
}

/* Why the name is refused, or NULL. */
static const char *bad_name(const char *name) {
    if (name[0] == '\0') {
        return "empty names are not allowed";
    }
    for (const unsigned char *p = (const unsigned char *)name; *p; ++p) {
        if (*p < 0x20 || *p == 0x7f) {
            return "control characters in names are not allowed";
        }
    }
    if (name[0] == '/') {
        return "absolute paths are not allowed";
    }
    for (const char *c = name; *c;) { /* each component */
        size_t n = strcspn(c, "/");
        if (n == 2 && c[0] == '.' && c[1] == '.') {
            return "'..' components are not allowed";
        }
        c += n;
        c += *c == '/';
    }
    if (strlen(name) > SCENE_STORE_NAME_MAX) {
        return "names longer than 1024 bytes are not allowed";
    }
    return NULL;
}

/* Why the entry's type is refused, or NULL; *link is set to the link target if any. */
static const char *bad_type(struct archive_entry *e, const char **link) {
    *link = NULL;
    if ((*link = archive_entry_hardlink(e)) != NULL) {
        return "hard links are not allowed";
    }
    if ((*link = archive_entry_symlink(e)) != NULL) {
        return "symbolic links are not allowed";
    }
    switch (archive_entry_filetype(e)) {
        case AE_IFREG:
        case AE_IFDIR:
            return NULL;
        case AE_IFLNK:
            return "symbolic links are not allowed";
        case AE_IFCHR:
        case AE_IFBLK:
            return "device entries are not allowed";
        case AE_IFIFO:
            return "fifos are not allowed";
        case AE_IFSOCK:
            return "sockets are not allowed";
        default:
            return "only regular files and folders are allowed";
    }
}

/* name without "." and empty components ("./a//b/" -> "a/b"), malloc'd. */
static char *normalize(const char *name) {
    char *out = malloc(strlen(name) + 1);
    if (!out) {
        return NULL;
    }
    size_t o = 0;
    for (const char *c = name; *c;) {
        size_t n = strcspn(c, "/");
        if (n > 0 && !(n == 1 && c[0] == '.')) {
            if (o > 0) {
                out[o++] = '/';
            }
            memcpy(out + o, c, n);
            o += n;
        }
        c += n;
        c += *c == '/';
    }
    out[o] = '\0';
    return out;
}

/* Copies the entry's data to disk, counting the bytes against the limit. */
static bo_status copy_data(extract *x, const char *quoted, bo_error *err) {
    for (;;) {
        la_ssize_t n = archive_read_data(x->in, x->copy, sizeof x->copy);
        if (n < 0) {
            return read_fail(x, quoted, err);
        }
        if (n == 0) {
            return BO_OK;
        }
        /* More data than the header declared (a GNU sparse map can do it): the upload's
         * fault, before archive_write_disk refuses it for a reason of its own. */
        if ((uint64_t)n > x->allowed) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "tar entry %" PRIu32 " '%s': holds more data than its header "
                                "declares",
                                x->n_entries, quoted);
        }
        x->allowed -= (uint64_t)n;
        if ((uint64_t)n > x->lim->max_unpacked_bytes - x->copied) { /* copied <= max */
            return bo_error_set(err, BO_ERR_LIMIT,
                                "tar entry %" PRIu32 " '%s': the unpacked files exceed the limit "
                                "of %" PRIu64 " bytes",
                                x->n_entries, quoted, x->lim->max_unpacked_bytes);
        }
        x->copied += (uint64_t)n;
        if (archive_write_data(x->out, x->copy, (size_t)n) < 0) {
            return write_fail(x, quoted, err);
        }
    }
}

/* Writes the checked entry to full (under dest), with our modes: nothing of the tar's
 * owner, permission bits or times is kept. */
static bo_status write_entry(extract *x, struct archive_entry *e, const char *full, bool is_dir,
                             const char *quoted, bo_error *err) {
    archive_entry_set_pathname(e, full);
    archive_entry_set_perm(e, is_dir ? 0755 : 0644);
    if (archive_write_header(x->out, e) < ARCHIVE_WARN) {
        return write_fail(x, quoted, err);
    }
    if (!is_dir) {
        bo_status st = copy_data(x, quoted, err);
        if (st != BO_OK) {
            return st;
        }
    }
    if (archive_write_finish_entry(x->out) < ARCHIVE_WARN) {
        return write_fail(x, quoted, err);
    }
    return BO_OK;
}

static bo_status extract_entry(extract *x, struct archive_entry *e, bo_error *err) {
    x->n_entries += 1;
    const char *name = archive_entry_pathname(e);
    char quoted[200];
    quote_name(name ? name : "", quoted, sizeof quoted);
    if (x->n_entries > x->lim->max_entries) {
        return bo_error_set(err, BO_ERR_LIMIT,
                            "tar entry %" PRIu32 " '%s': the tar has more than %" PRIu32
                            " entries (the limit)",
                            x->n_entries, quoted, x->lim->max_entries);
    }
    if (!name) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "tar entry %" PRIu32 ": its name cannot be read", x->n_entries);
    }
    const char *why = bad_name(name);
    const char *link = NULL;
    if (why || (why = bad_type(e, &link)) != NULL) {
        char qlink[200] = "";
        if (link) {
            quote_name(link, qlink, sizeof qlink);
        }
        return bo_error_set(err, BO_ERR_INVALID_ARG, "tar entry %" PRIu32 " '%s': %s%s%s%s",
                            x->n_entries, quoted, why, link ? " (-> '" : "", qlink,
                            link ? "')" : "");
    }
    bool is_dir = archive_entry_filetype(e) == AE_IFDIR;
    int64_t size = archive_entry_size_is_set(e) ? archive_entry_size(e) : 0;
    uint64_t usize = size > 0 ? (uint64_t)size : 0;
    if (usize > x->lim->max_unpacked_bytes - x->declared) { /* declared <= max: no wrap */
        return bo_error_set(err, BO_ERR_LIMIT,
                            "tar entry %" PRIu32 " '%s': the unpacked files would exceed the "
                            "limit of %" PRIu64 " bytes",
                            x->n_entries, quoted, x->lim->max_unpacked_bytes);
    }
    x->declared += usize;
    x->allowed = archive_entry_size_is_set(e) ? usize : UINT64_MAX;
    char *norm = normalize(name);
    char *full = norm && norm[0] ? scene_store__join(x->dest, norm) : NULL;
    bo_status st = BO_OK;
    if (!norm || (norm[0] && !full)) {
        st = bo_error_set(err, BO_ERR_NOMEM, "out of memory at tar entry %" PRIu32, x->n_entries);
    } else if (norm[0]) {
        st = write_entry(x, e, full, is_dir, quoted, err);
    } else if (!is_dir) { /* "./" as a folder is the scene folder itself: nothing to do */
        st = bo_error_set(err, BO_ERR_INVALID_ARG,
                          "tar entry %" PRIu32 " '%s': a file cannot name the top folder",
                          x->n_entries, quoted);
    }
    free(full);
    free(norm);
    return st;
}

/* Reads what libarchive left of the upload, so the hash covers every byte. */
static bo_status drain(extract *x, bo_error *err) {
    ssize_t n;
    while ((n = read_hashed(&x->rd)) > 0) {
    }
    if (n < 0) {
        int e = errno;
        bo_status st = bo_error_set(err, BO_ERR_IO, "cannot read the upload: %s", strerror(e));
        if (err && err->status == st && err->saved_errno == 0) {
            err->saved_errno = e;
        }
        return st;
    }
    return BO_OK;
}

static bo_status run(extract *x, const char *expect_id, bo_error *err) {
    if (archive_read_support_filter_gzip(x->in) < ARCHIVE_WARN ||
        archive_read_support_format_tar(x->in) < ARCHIVE_WARN ||
        archive_write_disk_set_options(x->out, DISK_FLAGS) < ARCHIVE_WARN) {
        return bo_error_set(err, BO_ERR_INTERNAL, "libarchive set-up failed: %s", text_of(x->in));
    }
    if (archive_read_open(x->in, &x->rd, NULL, reader_read, NULL) < ARCHIVE_WARN) {
        return read_fail(x, NULL, err);
    }
    bo_status st = BO_OK;
    for (;;) {
        struct archive_entry *e = NULL;
        int r = archive_read_next_header(x->in, &e);
        if (r == ARCHIVE_EOF) {
            break;
        }
        if (r < ARCHIVE_WARN) {
            return read_fail(x, NULL, err);
        }
        if ((st = extract_entry(x, e, err)) != BO_OK) {
            return st;
        }
    }
    if (archive_write_close(x->out) < ARCHIVE_WARN) { /* deferred folder fix-ups */
        return bo_error_set(err, BO_ERR_IO, "finishing the extraction into '%s' failed: %s",
                            x->dest, text_of(x->out));
    }
    if ((st = drain(x, err)) != BO_OK) {
        return st;
    }
    char hex[65];
    job_sha256_final_hex(&x->rd.sha, hex);
    if (strcmp(hex, expect_id) != 0) {
        return bo_error_set(err, BO_ERR_CONFLICT,
                            "the upload changed while it was stored (sha256 %s, then %s)",
                            expect_id, hex);
    }
    return BO_OK;
}

bo_status scene_store__extract_tar(int fd, const char *dest, const scene_store_limits *lim,
                                   const char *expect_id, bo_error *err) {
    extract *x = calloc(1, sizeof *x);
    if (!x) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the tar extraction");
    }
    x->dest = dest;
    x->lim = lim;
    x->rd.fd = fd;
    job_sha256_init(&x->rd.sha);
    x->in = archive_read_new();
    x->out = archive_write_disk_new();
    bo_status st;
    if (!x->in || !x->out) {
        st = bo_error_set(err, BO_ERR_NOMEM, "out of memory for the tar extraction");
    } else {
        st = run(x, expect_id, err);
    }
    /* Freeing closes both sides; a failed close after a failure adds nothing. */
    if (x->out && archive_write_free(x->out) != ARCHIVE_OK && st == BO_OK) {
        st = bo_error_set(err, BO_ERR_IO, "finishing the extraction into '%s' failed", dest);
    }
    if (x->in) {
        (void)archive_read_free(x->in); /* read side: nothing to flush */
    }
    free(x);
    return st;
}
