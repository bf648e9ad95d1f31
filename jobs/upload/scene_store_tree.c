/* Scene folders on disk: removing a tree, counting and fsyncing one, and the main-file
 * rule. Trees are walked breadth first with a list of folder paths (no recursion, one
 * descriptor open at a time), and symbolic links are never followed. */
#include "scene_store_internal.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef struct path_list {
    char **v;
    size_t n, cap;
} path_list;

/* Appends s (taken over; freed on failure). false when out of memory. */
static bool list_take(path_list *l, char *s) {
    if (!s) {
        return false;
    }
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 16;
        char **v = realloc(l->v, cap * sizeof *v);
        if (!v) {
            free(s);
            return false;
        }
        l->v = v;
        l->cap = cap;
    }
    l->v[l->n++] = s;
    return true;
}

static char *dup_str(const char *s) {
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) {
        memcpy(d, s, n);
    }
    return d;
}

static void list_free(path_list *l) {
    for (size_t i = 0; i < l->n; ++i) {
        free(l->v[i]);
    }
    free(l->v);
    l->v = NULL;
    l->n = l->cap = 0;
}

char *scene_store__join(const char *a, const char *b) {
    size_t n = strlen(a) + strlen(b) + 2;
    char *s = malloc(n);
    if (s) {
        (void)snprintf(s, n, "%s/%s", a, b); /* sized to fit */
    }
    return s;
}

bo_status scene_store__io_error(bo_error *err, const char *op, const char *path, int e) {
    bool fresh = err && err->status == BO_OK;
    bo_status st = e == ENOMEM ? BO_ERR_NOMEM : BO_ERR_IO;
    st = bo_error_set(err, st, "cannot %s '%s': %s", op, path, strerror(e));
    if (fresh) {
        err->saved_errno = e;
    }
    return st;
}

/* Keeps the first failure in *first. */
static void keep_first(bo_status *first, bo_status st) {
    if (*first == BO_OK) {
        *first = st;
    }
}

static bo_status nomem(bo_error *err, const char *what) {
    return bo_error_set(err, BO_ERR_NOMEM, "out of memory while %s", what);
}

/* Opens the folder path for reading without following a symbolic link at its end. */
static DIR *open_dir(const char *path, bo_error *err, bo_status *st) {
    int fd = open(path, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    DIR *d = fd >= 0 ? fdopendir(fd) : NULL;
    if (!d) {
        int e = errno;
        if (fd >= 0) {
            (void)close(fd);
        }
        *st = scene_store__io_error(err, "open the folder", path, e);
    }
    return d;
}

static bool is_dot(const char *name) {
    return strcmp(name, ".") == 0 || strcmp(name, "..") == 0;
}

/* Unlinks the non-folders in the folder dirs->v[i] and appends its subfolders. Failures
 * are kept in *first and the removal goes on (best effort). */
static void remove_files_in(path_list *dirs, size_t i, bo_error *err, bo_status *first) {
    bo_status st = BO_OK;
    DIR *d = open_dir(dirs->v[i], err, &st);
    if (!d) {
        keep_first(first, st);
        return;
    }
    struct dirent *de;
    for (errno = 0; (de = readdir(d)) != NULL; errno = 0) {
        if (is_dot(de->d_name)) {
            continue;
        }
        struct stat sb;
        int e = 0;
        const char *op = NULL;
        if (fstatat(dirfd(d), de->d_name, &sb, AT_SYMLINK_NOFOLLOW) != 0) {
            e = errno;
            op = "stat";
        } else if (S_ISDIR(sb.st_mode)) {
            if (!list_take(dirs, scene_store__join(dirs->v[i], de->d_name))) {
                keep_first(first, nomem(err, "listing a folder to remove"));
            }
        } else if (unlinkat(dirfd(d), de->d_name, 0) != 0) {
            e = errno;
            op = "remove";
        }
        if (op && e != ENOENT) {
            char *p = scene_store__join(dirs->v[i], de->d_name);
            keep_first(first, scene_store__io_error(err, op, p ? p : de->d_name, e));
            free(p);
        }
    }
    if (errno != 0) {
        keep_first(first, scene_store__io_error(err, "read the folder", dirs->v[i], errno));
    }
    (void)closedir(d); /* read-only descriptor: nothing to lose */
}

bo_status scene_store__remove_tree(const char *path, bo_error *err) {
    struct stat sb;
    if (lstat(path, &sb) != 0) {
        return errno == ENOENT ? BO_OK : scene_store__io_error(err, "stat", path, errno);
    }
    if (!S_ISDIR(sb.st_mode)) {
        if (unlink(path) != 0 && errno != ENOENT) {
            return scene_store__io_error(err, "remove", path, errno);
        }
        return BO_OK;
    }
    path_list dirs = {0};
    if (!list_take(&dirs, dup_str(path))) {
        return nomem(err, "removing a folder");
    }
    bo_status first = BO_OK;
    for (size_t i = 0; i < dirs.n; ++i) { /* dirs grows as subfolders are found */
        remove_files_in(&dirs, i, err, &first);
    }
    for (size_t i = dirs.n; i-- > 0;) { /* children were appended after their parents */
        if (rmdir(dirs.v[i]) != 0 && errno != ENOENT) {
            keep_first(&first, scene_store__io_error(err, "remove the folder", dirs.v[i], errno));
        }
    }
    list_free(&dirs);
    return first;
}

/* fsync of the regular file name in the folder dfd. */
static int fsync_at(int dfd, const char *name) {
    int fd = openat(dfd, name, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) {
        return errno;
    }
    int e = fsync(fd) != 0 ? errno : 0;
    if (close(fd) != 0 && e == 0) {
        e = errno;
    }
    return e;
}

/* One folder of the walk: counts (and fsyncs) its files, appends its subfolders, then
 * fsyncs the folder itself. */
static bo_status walk_dir(path_list *dirs, size_t i, bool do_fsync, uint32_t *files,
                          uint64_t *bytes, bo_error *err) {
    bo_status st = BO_OK;
    DIR *d = open_dir(dirs->v[i], err, &st);
    if (!d) {
        return st;
    }
    struct dirent *de;
    for (errno = 0; st == BO_OK && (de = readdir(d)) != NULL; errno = 0) {
        if (is_dot(de->d_name)) {
            continue;
        }
        char *p = scene_store__join(dirs->v[i], de->d_name);
        struct stat sb;
        int e;
        if (!p) {
            st = nomem(err, "walking a scene folder");
        } else if (fstatat(dirfd(d), de->d_name, &sb, AT_SYMLINK_NOFOLLOW) != 0) {
            st = scene_store__io_error(err, "stat", p, errno);
        } else if (S_ISDIR(sb.st_mode)) {
            st = list_take(dirs, p) ? BO_OK : nomem(err, "walking a scene folder");
            p = NULL; /* taken over, or freed by list_take */
        } else if (!S_ISREG(sb.st_mode)) {
            st = bo_error_set(err, BO_ERR_INTERNAL,
                              "'%s' in a scene folder is neither a regular file nor a folder", p);
        } else if (do_fsync && (e = fsync_at(dirfd(d), de->d_name)) != 0) {
            st = scene_store__io_error(err, "fsync", p, e);
        } else {
            *files += 1;
            *bytes += (uint64_t)sb.st_size;
        }
        free(p);
    }
    if (st == BO_OK && errno != 0) {
        st = scene_store__io_error(err, "read the folder", dirs->v[i], errno);
    }
    if (st == BO_OK && do_fsync && fsync(dirfd(d)) != 0 && errno != EINVAL) {
        st = scene_store__io_error(err, "fsync the folder", dirs->v[i], errno);
    }
    (void)closedir(d); /* read-only descriptor, already fsynced */
    return st;
}

bo_status scene_store__walk(const char *dir, bool do_fsync, uint32_t *files, uint64_t *bytes,
                            bo_error *err) {
    *files = 0;
    *bytes = 0;
    path_list dirs = {0};
    if (!list_take(&dirs, dup_str(dir))) {
        return nomem(err, "walking a scene folder");
    }
    bo_status st = BO_OK;
    for (size_t i = 0; st == BO_OK && i < dirs.n; ++i) {
        st = walk_dir(&dirs, i, do_fsync, files, bytes, err);
    }
    list_free(&dirs);
    return st;
}

/* ---- the main-file rule ---- */

typedef struct top_listing {
    path_list pov;   /* regular files named *.pov (any case) */
    path_list other; /* everything else; folders with a trailing '/' */
    size_t n_dirs;
} top_listing;

static bool has_pov_suffix(const char *name) {
    size_t n = strlen(name);
    if (n < 5) { /* at least one character before ".pov" */
        return false;
    }
    const char *s = name + n - 4;
    return s[0] == '.' && (s[1] | 0x20) == 'p' && (s[2] | 0x20) == 'o' && (s[3] | 0x20) == 'v';
}

static bo_status list_top(const char *dir, top_listing *t, bo_error *err) {
    bo_status st = BO_OK;
    DIR *d = open_dir(dir, err, &st);
    if (!d) {
        return st;
    }
    struct dirent *de;
    for (errno = 0; st == BO_OK && (de = readdir(d)) != NULL; errno = 0) {
        if (is_dot(de->d_name)) {
            continue;
        }
        struct stat sb;
        if (fstatat(dirfd(d), de->d_name, &sb, AT_SYMLINK_NOFOLLOW) != 0) {
            char *p = scene_store__join(dir, de->d_name);
            st = scene_store__io_error(err, "stat", p ? p : de->d_name, errno);
            free(p);
            break;
        }
        bool ok;
        if (S_ISREG(sb.st_mode) && has_pov_suffix(de->d_name)) {
            ok = list_take(&t->pov, dup_str(de->d_name));
        } else if (S_ISDIR(sb.st_mode)) {
            t->n_dirs += 1;
            ok = list_take(&t->other, scene_store__join(de->d_name, ""));
        } else {
            ok = list_take(&t->other, dup_str(de->d_name));
        }
        if (!ok) {
            st = nomem(err, "listing a scene folder");
        }
    }
    if (st == BO_OK && errno != 0) {
        st = scene_store__io_error(err, "read the folder", dir, errno);
    }
    (void)closedir(d);
    return st;
}

static void listing_free(top_listing *t) {
    list_free(&t->pov);
    list_free(&t->other);
    t->n_dirs = 0;
}

static int cmp_str(const void *a, const void *b) {
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* "a, b, c" into buf, cut with ", ..." when it does not fit; "nothing" when empty. */
static void join_names(const path_list *l, char *buf, size_t size) {
    if (l->n == 0) {
        (void)snprintf(buf, size, "nothing");
        return;
    }
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < l->n; ++i) {
        size_t need = strlen(l->v[i]) + (i ? 2 : 0);
        if (used + need + 6 >= size) { /* room for ", ..." and the NUL */
            (void)snprintf(buf + used, size - used, "%s...", i ? ", " : "");
            return;
        }
        int w = snprintf(buf + used, size - used, "%s%s", i ? ", " : "", l->v[i]);
        used += w > 0 ? (size_t)w : 0;
    }
}

static void sort_names(path_list *l) {
    if (l->n > 1) { /* qsort(NULL, 0, ...) is undefined */
        qsort(l->v, l->n, sizeof *l->v, cmp_str);
    }
}

#define NO_MAIN SIZE_MAX

/* Index of the only .pov, else of scene.pov, else of main.pov, else NO_MAIN. */
static size_t choose_main(const path_list *pov) {
    if (pov->n == 1) {
        return 0;
    }
    size_t scene = NO_MAIN, main_pov = NO_MAIN;
    for (size_t i = 0; i < pov->n; ++i) {
        if (strcmp(pov->v[i], "scene.pov") == 0) {
            scene = i;
        } else if (strcmp(pov->v[i], "main.pov") == 0) {
            main_pov = i;
        }
    }
    return scene != NO_MAIN ? scene : main_pov;
}

bo_status scene_store__find_main(const char *dir, char main_file[256], bo_error *err) {
    main_file[0] = '\0';
    top_listing t = {0};
    char *sub = NULL;
    char prefix[256] = "";
    bo_status st = list_top(dir, &t, err);
    if (st == BO_OK && t.pov.n == 0 && t.other.n == 1 && t.n_dirs == 1) {
        /* One wrapping folder: its contents are the top level. */
        size_t n = strlen(t.other.v[0]); /* "room/" */
        if (n >= sizeof prefix) {
            st =
                bo_error_set(err, BO_ERR_INVALID_ARG, "folder name '%s' is too long", t.other.v[0]);
        } else {
            memcpy(prefix, t.other.v[0], n + 1);
            sub = scene_store__join(dir, prefix);
            listing_free(&t);
            st = sub ? list_top(sub, &t, err) : nomem(err, "listing a scene folder");
        }
    }
    if (st != BO_OK) {
        goto done;
    }
    sort_names(&t.pov);
    sort_names(&t.other);
    size_t idx = choose_main(&t.pov);
    char names[320];
    if (idx == NO_MAIN && t.pov.n == 0) {
        join_names(&t.other, names, sizeof names);
        st = bo_error_set(err, BO_ERR_INVALID_ARG,
                          "no .pov file at the top level of the scene%s%s%s; found: %s",
                          prefix[0] ? " (inside '" : "", prefix, prefix[0] ? "')" : "", names);
    } else if (idx == NO_MAIN) {
        join_names(&t.pov, names, sizeof names);
        st = bo_error_set(err, BO_ERR_INVALID_ARG,
                          "%zu .pov files at the top level of the scene%s%s%s and none is "
                          "scene.pov or main.pov: %s",
                          t.pov.n, prefix[0] ? " (inside '" : "", prefix, prefix[0] ? "')" : "",
                          names);
    } else {
        /* idx < t.pov.n, so v is set (list_take); the analyzer cannot tie n to v. */
        const char *chosen = t.pov.v[idx]; /* NOLINT(clang-analyzer-core.NullDereference) */
        size_t np = strlen(prefix), nc = strlen(chosen);
        if (np + nc >= 256) {
            st = bo_error_set(err, BO_ERR_INVALID_ARG,
                              "main file name '%s%s' is longer than 255 bytes", prefix, chosen);
        } else {
            memcpy(main_file, prefix, np);
            memcpy(main_file + np, chosen, nc + 1);
        }
    }
done:
    free(sub);
    listing_free(&t);
    return st;
}
