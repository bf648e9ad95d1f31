/* Finding and reading scene files: #include search, confinement for service mode.
 *
 * This is the one file of the scenes module that uses POSIX (realpath, stat): a
 * confined include has to be checked against where its path really leads, through
 * symlinks, and ISO C has no way to ask. It also holds the large-buffer allocator
 * (fstat for a file's size, Linux's madvise for transparent huge pages). */
#define _XOPEN_SOURCE 700 /* realpath is XSI */
#if defined(__linux__)
#define _DEFAULT_SOURCE /* madvise's MADV_HUGEPAGE (Linux) */
#endif

#include "parse_internal.h"

#include <errno.h>
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#if defined(__linux__)
#include <sys/mman.h>
#endif

char *scene__realpath(const char *path) {
    return realpath(path, NULL);
}

char *scene__dirname(const char *path) {
    const char *slash = strrchr(path, '/');
    size_t n = slash ? (size_t)(slash - path) : 0;
    if (slash && n == 0) {
        n = 1; /* "/x" lives in "/" */
    }
    char *d = malloc(n + 1);
    if (d) {
        memcpy(d, path, n);
        d[n] = '\0';
    }
    return d;
}

static bool is_regular(const char *path) {
    struct stat sb;
    return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

static char *join(const char *dir, const char *name) {
    size_t a = strlen(dir), b = strlen(name);
    char *s = malloc(a + b + 2);
    if (s) {
        memcpy(s, dir, a);
        s[a] = '/';
        memcpy(s + a + 1, name, b + 1);
    }
    return s;
}

/* True when a path component of name is "..". */
static bool has_dotdot(const char *name) {
    for (const char *c = name; *c;) {
        const char *e = strchr(c, '/');
        size_t n = e ? (size_t)(e - c) : strlen(c);
        if (n == 2 && c[0] == '.' && c[1] == '.') {
            return true;
        }
        c += n;
        while (*c == '/') {
            ++c;
        }
    }
    return false;
}

/* Found: canonical path as well, or an error naming the path. */
static bo_status found(parser *p, const token *t, char *cand, char **path, char **real) {
    *real = scene__realpath(cand);
    if (!*real) {
        int e = errno;
        bo_status st = scene__error_at(p, t, BO_ERR_IO, "include \"%s\": %s", cand, strerror(e));
        free(cand);
        return st;
    }
    *path = cand;
    return BO_OK;
}

static bo_status resolve_confined(parser *p, const token *t, const char *dir, const char *name,
                                  char **path, char **real) {
    if (name[0] == '/') {
        return scene__error_at(p, t, BO_ERR_INVALID_ARG,
                               "include \"%s\" refused: absolute paths are not allowed in "
                               "confined mode",
                               name);
    }
    if (has_dotdot(name)) {
        return scene__error_at(p, t, BO_ERR_INVALID_ARG,
                               "include \"%s\" refused: '..' is not allowed in confined mode",
                               name);
    }
    if (!p->confine_root) {
        return scene__error_at(p, t, BO_ERR_INVALID_ARG,
                               "include \"%s\" refused: the scene has no folder", name);
    }
    char *cand = join(dir, name);
    if (!cand) {
        return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
    }
    if (!is_regular(cand)) {
        free(cand);
        return scene__error_at(p, t, BO_ERR_NOT_FOUND,
                               "include file \"%s\" not found in the scene folder", name);
    }
    TRY(found(p, t, cand, path, real));
    size_t rl = strlen(p->confine_root);
    bool inside = strncmp(*real, p->confine_root, rl) == 0 &&
                  (p->confine_root[rl - 1] == '/' || (*real)[rl] == '/');
    if (!inside) {
        free(*path);
        free(*real);
        *path = *real = NULL;
        return scene__error_at(p, t, BO_ERR_INVALID_ARG,
                               "include \"%s\" refused: it leads outside the scene folder "
                               "(through a symlink)",
                               name);
    }
    return BO_OK;
}

bo_status scene__include_resolve(parser *p, const token *t, const char *name, char **path,
                                 char **real) {
    *path = *real = NULL;
    const src_file *cur = &p->files[p->stack[p->n_stack - 1].file];
    if (strlen(name) != t->len || name[0] == '\0') {
        return scene__error_at(p, t, BO_ERR_PARSE, "include file name is empty or holds a NUL");
    }
    if (!cur->dir || cur->dir[0] == '\0') {
        return scene__error_at(p, t, BO_ERR_NOT_FOUND,
                               "include \"%s\": no folder to look in (scene given as a string)",
                               name);
    }
    if (p->opt.confined) {
        return resolve_confined(p, t, cur->dir, name, path, real);
    }
    if (name[0] == '/') {
        char *cand = malloc(strlen(name) + 1);
        if (!cand) {
            return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
        }
        memcpy(cand, name, strlen(name) + 1);
        if (is_regular(cand)) {
            return found(p, t, cand, path, real);
        }
        free(cand);
        return scene__error_at(p, t, BO_ERR_NOT_FOUND, "include file \"%s\" not found", name);
    }
    for (size_t i = 0; i <= p->opt.n_library_paths; ++i) {
        const char *dir = i == 0 ? cur->dir : p->opt.library_paths[i - 1];
        char *cand = join(dir, name);
        if (!cand) {
            return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
        }
        if (is_regular(cand)) {
            return found(p, t, cand, path, real);
        }
        free(cand);
    }
    return scene__error_at(p, t, BO_ERR_NOT_FOUND,
                           "include file \"%s\" not found (looked in %s and %zu library path%s)",
                           name, cur->dir, p->opt.n_library_paths,
                           p->opt.n_library_paths == 1 ? "" : "s");
}

#define HUGE_PAGE     ((size_t)2 << 20)
#define HUGE_PAGE_MIN ((size_t)2 << 20)

void *scene__alloc_large(size_t size) {
#if defined(MADV_HUGEPAGE)
    /* Each 4 KiB page costs a fault on first touch (and a TLB entry while read), which
     * on virtual machines is as much as the parsing of its text: transparent huge pages
     * (when the system allows them for madvise'd memory) take one fault per 2 MiB. */
    if (size >= HUGE_PAGE_MIN && size <= SIZE_MAX - HUGE_PAGE) {
        size_t rounded = (size + HUGE_PAGE - 1) / HUGE_PAGE * HUGE_PAGE;
        void *p = aligned_alloc(HUGE_PAGE, rounded);
        if (p) {
            (void)madvise(p, rounded, MADV_HUGEPAGE); /* only advice: ignore a refusal */
            return p;
        }
    }
#endif
    return malloc(size);
}

void *scene__realloc_large(void *p, size_t old_size, size_t new_size) {
    if (!p) {
        return scene__alloc_large(new_size);
    }
    if (new_size >= HUGE_PAGE_MIN && new_size > old_size) {
        /* a move, not realloc: realloc would extend small pages, and glibc's realloc of
         * an aligned_alloc block falls back to a plain malloc (no huge pages) */
        void *n = scene__alloc_large(new_size);
        if (n) {
            memcpy(n, p, old_size);
            free(p);
        }
        return n;
    }
    return realloc(p, new_size);
}

/* The size of the regular file f, for a one-time allocation; 0 when unknown. */
static size_t size_hint(FILE *f) {
    struct stat sb;
    if (fstat(fileno(f), &sb) != 0 || !S_ISREG(sb.st_mode) || sb.st_size <= 0 ||
        (uintmax_t)sb.st_size >= SIZE_MAX / 4) {
        return 0;
    }
    return (size_t)sb.st_size;
}

bo_status scene__read_file(const char *path, uint64_t max, char **data, size_t *len,
                           bo_error *err) {
    *data = NULL;
    *len = 0;
    FILE *f = fopen(path, "rb");
    if (!f) {
        int e = errno;
        bo_status st = bo_error_set(err, e == ENOENT ? BO_ERR_NOT_FOUND : BO_ERR_IO,
                                    "%s: cannot open: %s", path, strerror(e));
        if (err) {
            err->saved_errno = e;
        }
        return st;
    }
    bo_status st = BO_OK;
    /* Room for the whole file (at most max + 1 bytes, enough to see it is too large) and
     * the NUL; the loop still grows the buffer for a file that grows meanwhile. */
    size_t cap = (size_t)1 << 16, n = 0;
    size_t hint = size_hint(f);
    if (hint > 0) {
        uint64_t want = (uint64_t)hint < max ? (uint64_t)hint : max;
        if (want + 1 > cap && want < SIZE_MAX / 4) {
            cap = (size_t)want + 1;
        }
    }
    char *buf = scene__alloc_large(cap + 1);
    for (;;) {
        if (!buf) {
            st = bo_error_set(err, BO_ERR_NOMEM, "%s: out of memory reading it", path);
            break;
        }
        if ((uint64_t)n > max) {
            st = bo_error_set(err, BO_ERR_LIMIT, "%s: larger than %llu bytes", path,
                              (unsigned long long)max);
            break;
        }
        if (n == cap) {
            char *nb = cap <= SIZE_MAX / 4 ? realloc(buf, cap * 2 + 1) : NULL;
            if (!nb) {
                free(buf);
                buf = NULL;
                continue;
            }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) {
            if (ferror(f)) {
                int e = errno;
                st = bo_error_set(err, BO_ERR_IO, "%s: read failed: %s", path, strerror(e));
            }
            break;
        }
    }
    if (fclose(f) != 0 && st == BO_OK) {
        st = bo_error_set(err, BO_ERR_IO, "%s: close failed", path);
    }
    if (st != BO_OK) {
        free(buf);
        return st;
    }
    buf[n] = '\0';
    *data = buf;
    *len = n;
    return BO_OK;
}
