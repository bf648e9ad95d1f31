/* The scene store: content-addressed scene folders under ROOT/<sha256>/. This file holds
 * the public entry points, the hashing of uploads and the raw .pov copy; tars are
 * extracted in scene_store_tar.c, and folders are walked in scene_store_tree.c. */
#include "jobs/scene_store.h"

#include "jobs/sha256.h"
#include "scene_store_internal.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define TMP_PREFIX     ".tmp-"
#define RAW_SCENE_NAME "scene.pov"

void scene_store_limits_defaults(scene_store_limits *lim) {
    lim->max_unpacked_bytes = (uint64_t)256 << 20;
    lim->max_entries = 1000;
}

/* ---- helpers ---- */

static bo_status nomem(bo_error *err, const char *what) {
    return bo_error_set(err, BO_ERR_NOMEM, "out of memory while %s", what);
}

/* read(2) retrying on EINTR. */
static ssize_t read_some(int fd, void *buf, size_t n) {
    ssize_t r;
    do {
        r = read(fd, buf, n);
    } while (r < 0 && errno == EINTR);
    return r;
}

static int write_all(int fd, const uint8_t *p, size_t n) {
    while (n > 0) {
        ssize_t w = write(fd, p, n);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w < 0) {
            return errno;
        }
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

static bo_status fsync_dir(const char *path, bo_error *err) {
    int fd = open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) {
        return scene_store__io_error(err, "open the folder", path, errno);
    }
    int e = fsync(fd) != 0 && errno != EINVAL ? errno : 0;
    if (close(fd) != 0 && e == 0) {
        e = errno;
    }
    return e ? scene_store__io_error(err, "fsync the folder", path, e) : BO_OK;
}

/* mkdir -p path. */
static bo_status make_dirs(const char *path, bo_error *err) {
    size_t n = strlen(path);
    char *p = malloc(n + 1);
    if (!p) {
        return nomem(err, "creating the scene store folder");
    }
    memcpy(p, path, n + 1);
    bo_status st = BO_OK;
    for (size_t i = 1; i <= n && st == BO_OK; ++i) {
        if (p[i] != '/' && p[i] != '\0') {
            continue;
        }
        char c = p[i];
        p[i] = '\0';
        if (mkdir(p, 0777) != 0 && errno != EEXIST) {
            st = scene_store__io_error(err, "create the folder", p, errno);
        }
        p[i] = c;
    }
    free(p);
    struct stat sb;
    if (st == BO_OK && stat(path, &sb) != 0) {
        st = scene_store__io_error(err, "stat", path, errno);
    } else if (st == BO_OK && !S_ISDIR(sb.st_mode)) {
        st = bo_error_set(err, BO_ERR_IO, "the scene store '%s' exists and is not a folder", path);
    }
    return st;
}

/* 64 lowercase hex digits. */
static bool id_is_valid(const char *id) {
    for (int i = 0; i < SCENE_ID_LEN; ++i) {
        char c = id[i];
        if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) {
            return false;
        }
    }
    return id[SCENE_ID_LEN] == '\0';
}

/* Up to 80 characters of s for a message, anything outside printable ASCII as '?'. */
static void printable(const char *s, char out[84]) {
    size_t o = 0;
    for (; s[o] && o < 80; ++o) {
        unsigned char c = (unsigned char)s[o];
        if (c >= 0x20 && c < 0x7f) {
            out[o] = s[o];
        } else {
            out[o] = '?';
        }
    }
    if (s[o]) {
        memcpy(out + o, "...", 3);
        o += 3;
    }
    out[o] = '\0';
}

/* Hashes the whole upload, chunk by chunk. */
static bo_status hash_upload(int fd, const char *path, char id[SCENE_ID_SIZE],
                             uint64_t *n_bytes /* out */, bo_error *err) {
    uint8_t *buf = malloc(SCENE_STORE_CHUNK);
    if (!buf) {
        return nomem(err, "hashing the upload");
    }
    job_sha256 sha;
    job_sha256_init(&sha);
    *n_bytes = 0;
    ssize_t n;
    while ((n = read_some(fd, buf, SCENE_STORE_CHUNK)) > 0) {
        job_sha256_update(&sha, buf, (size_t)n);
        *n_bytes += (uint64_t)n;
    }
    int e = errno;
    free(buf);
    if (n < 0) {
        return scene_store__io_error(err, "read the upload", path, e);
    }
    job_sha256_final_hex(&sha, id);
    return BO_OK;
}

/* Copies the raw .pov from fd (at its start) to dir/scene.pov, hashing it again. */
static bo_status copy_pov(int fd, const char *upload_path, const char *dir, const char *id,
                          bo_error *err) {
    char *path = scene_store__join(dir, RAW_SCENE_NAME);
    uint8_t *buf = malloc(SCENE_STORE_CHUNK);
    int out = -1;
    bo_status st = BO_OK;
    if (!path || !buf) {
        st = nomem(err, "storing the .pov upload");
        goto done;
    }
    out = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (out < 0) {
        st = scene_store__io_error(err, "create", path, errno);
        goto done;
    }
    job_sha256 sha;
    job_sha256_init(&sha);
    ssize_t n;
    int e = 0;
    while (e == 0 && (n = read_some(fd, buf, SCENE_STORE_CHUNK)) != 0) {
        if (n < 0) {
            st = scene_store__io_error(err, "read the upload", upload_path, errno);
            goto done;
        }
        job_sha256_update(&sha, buf, (size_t)n);
        e = write_all(out, buf, (size_t)n);
    }
    if (e != 0) {
        st = scene_store__io_error(err, "write", path, e);
        goto done;
    }
    char hex[SCENE_ID_SIZE];
    job_sha256_final_hex(&sha, hex);
    if (strcmp(hex, id) != 0) {
        st = bo_error_set(err, BO_ERR_CONFLICT,
                          "the upload '%s' changed while it was stored (sha256 %s, then %s)",
                          upload_path, id, hex);
    }
done:
    if (out >= 0 && close(out) != 0 && st == BO_OK) {
        st = scene_store__io_error(err, "close", path, errno);
    }
    free(buf);
    free(path);
    return st;
}

/* files, bytes and main_file of the stored scene folder dir. */
static bo_status describe(const char *dir, scene_store_info *out, bo_error *err) {
    bo_status st = scene_store__walk(dir, false, &out->files, &out->bytes, err);
    return st == BO_OK ? scene_store__find_main(dir, out->main_file, err) : st;
}

/* Writes the upload into a new ROOT/.tmp-XXXXXX/, applies the main-file rule, fsyncs
 * the tree and renames it to final. Another put of the same bytes winning the rename
 * makes this one `existed`. */
static bo_status store_new(int fd, const char *upload_path, scene_upload_kind kind,
                           const scene_store_limits *lim, const char *real_root, const char *final,
                           const char *id, scene_store_info *out, bo_error *err) {
    char *tmp = scene_store__join(real_root, TMP_PREFIX "XXXXXX");
    if (!tmp) {
        return nomem(err, "storing a scene");
    }
    if (!mkdtemp(tmp)) {
        bo_status st = scene_store__io_error(err, "create a temporary folder in", real_root, errno);
        free(tmp);
        return st;
    }
    bo_status st = BO_OK;
    if (chmod(tmp, 0755) != 0) {
        st = scene_store__io_error(err, "chmod", tmp, errno);
    } else if (lseek(fd, 0, SEEK_SET) != 0) {
        st = scene_store__io_error(err, "rewind the upload", upload_path, errno);
    } else if (kind == SCENE_UPLOAD_POV) {
        st = copy_pov(fd, upload_path, tmp, id, err);
    } else {
        st = scene_store__extract_tar(fd, tmp, lim, id, err);
    }
    if (st == BO_OK) {
        st = scene_store__find_main(tmp, out->main_file, err);
    }
    if (st == BO_OK) {
        st = scene_store__walk(tmp, true, &out->files, &out->bytes, err);
    }
    bool tmp_left = true;
    if (st == BO_OK) {
        int e = rename(tmp, final) == 0 ? 0 : errno;
        if (e == 0) {
            tmp_left = false;
            st = fsync_dir(real_root, err);
        } else if (e == EEXIST || e == ENOTEMPTY) {
            out->existed = true; /* another put stored the same bytes first */
            st = describe(final, out, err);
        } else {
            st = scene_store__io_error(err, "rename the new scene folder to", final, e);
        }
    }
    if (tmp_left) {
        /* Best effort, and silent: the put's own outcome stands, and scene_store_open
         * removes what is left. */
        (void)scene_store__remove_tree(tmp, NULL);
    }
    free(tmp);
    return st;
}

/* ---- public ---- */

bo_status scene_store_open(const char *root, bo_error *err) {
    if (!root || !root[0]) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "the scene store folder name is empty");
    }
    bo_status st = make_dirs(root, err);
    if (st != BO_OK) {
        return st;
    }
    int fd = open(root, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    DIR *d = fd >= 0 ? fdopendir(fd) : NULL;
    if (!d) {
        int e = errno;
        if (fd >= 0) {
            (void)close(fd);
        }
        return scene_store__io_error(err, "open the folder", root, e);
    }
    struct dirent *de;
    for (errno = 0; st == BO_OK && (de = readdir(d)) != NULL; errno = 0) {
        if (strncmp(de->d_name, TMP_PREFIX, strlen(TMP_PREFIX)) != 0) {
            continue;
        }
        char *p = scene_store__join(root, de->d_name);
        st = p ? scene_store__remove_tree(p, err) : nomem(err, "cleaning the scene store");
        free(p);
    }
    if (st == BO_OK && errno != 0) {
        st = scene_store__io_error(err, "read the folder", root, errno);
    }
    (void)closedir(d); /* read-only descriptor */
    return st;
}

bo_status scene_store_put(const char *root, const char *upload_path, scene_upload_kind kind,
                          const scene_store_limits *lim, scene_store_info *out, bo_error *err) {
    memset(out, 0, sizeof *out);
    scene_store_limits defaults;
    if (!lim) {
        scene_store_limits_defaults(&defaults);
        lim = &defaults;
    }
    if (kind != SCENE_UPLOAD_POV && kind != SCENE_UPLOAD_TAR) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown scene upload kind %d", (int)kind);
    }
    char *real_root = NULL, *final = NULL;
    char id[SCENE_ID_SIZE];
    uint64_t n_bytes = 0;
    bo_status st = BO_OK;
    int fd = open(upload_path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        st = scene_store__io_error(err, "open the upload", upload_path, errno);
        goto done;
    }
    if ((st = hash_upload(fd, upload_path, id, &n_bytes, err)) != BO_OK) {
        goto done;
    }
    if (n_bytes == 0) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "the %s upload is empty",
                          kind == SCENE_UPLOAD_POV ? ".pov" : "tar");
        goto done;
    }
    if (kind == SCENE_UPLOAD_POV && n_bytes > lim->max_unpacked_bytes) {
        st = bo_error_set(err, BO_ERR_LIMIT,
                          "the .pov upload is %" PRIu64 " bytes, over the limit of %" PRIu64,
                          n_bytes, lim->max_unpacked_bytes);
        goto done;
    }
    /* libarchive's symlink check refuses any symbolic link on the way to the target, so
     * the store works with ROOT's canonical name. */
    real_root = realpath(root, NULL);
    if (!real_root) {
        st = scene_store__io_error(err, "resolve the scene store folder", root, errno);
        goto done;
    }
    final = scene_store__join(real_root, id);
    if (!final) {
        st = nomem(err, "storing a scene");
        goto done;
    }
    struct stat sb;
    if (lstat(final, &sb) == 0) {
        out->existed = true;
        /* Best effort: a failed touch only shortens the scene's retention. */
        (void)utimensat(AT_FDCWD, final, NULL, 0);
        st = describe(final, out, err);
    } else if (errno != ENOENT) {
        st = scene_store__io_error(err, "stat", final, errno);
    } else {
        st = store_new(fd, upload_path, kind, lim, real_root, final, id, out, err);
    }
done:
    if (fd >= 0) {
        (void)close(fd); /* read-only */
    }
    if (st == BO_OK) {
        memcpy(out->id, id, sizeof out->id);
    } else {
        memset(out, 0, sizeof *out);
    }
    free(final);
    free(real_root);
    return st;
}

bo_status scene_store_main_path(const char *root, const char *id, char *buf, size_t size,
                                bo_error *err) {
    if (size > 0) {
        buf[0] = '\0';
    }
    if (!id || !id_is_valid(id)) {
        char shown[84];
        printable(id ? id : "(null)", shown);
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "malformed scene id '%s': expected 64 lowercase hex digits", shown);
    }
    char *dir = scene_store__join(root, id);
    if (!dir) {
        return nomem(err, "finding a scene");
    }
    char main_file[256];
    struct stat sb;
    bo_status st = BO_OK;
    if (lstat(dir, &sb) != 0) {
        st = errno == ENOENT
                 ? bo_error_set(err, BO_ERR_NOT_FOUND, "scene %s is not stored in '%s'", id, root)
                 : scene_store__io_error(err, "stat", dir, errno);
    } else if (!S_ISDIR(sb.st_mode)) {
        st = bo_error_set(err, BO_ERR_INTERNAL, "'%s' in the scene store is not a folder", dir);
    } else if ((st = scene_store__find_main(dir, main_file, err)) == BO_OK) {
        int n = snprintf(buf, size, "%s/%s", dir, main_file);
        if (n < 0 || (size_t)n >= size) {
            if (size > 0) {
                buf[0] = '\0';
            }
            st = bo_error_set(err, BO_ERR_INVALID_ARG,
                              "a buffer of %zu bytes is too small for '%s/%s'", size, dir,
                              main_file);
        }
    }
    free(dir);
    return st;
}

bo_status scene_store_remove(const char *root, const char *id, bo_error *err) {
    if (!id || !id_is_valid(id)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "malformed scene id");
    }
    bo_status st = BO_OK;
    char *dir = scene_store__join(root, id);
    char *gone = scene_store__join(root, TMP_PREFIX "gone-XXXXXX");
    if (!dir || !gone) {
        free(dir);
        free(gone);
        return nomem(err, "removing a scene");
    }
    /* mkdtemp reserves a unique name; rename then replaces that empty folder. */
    if (!mkdtemp(gone)) {
        st = scene_store__io_error(err, "create a temporary folder in", root, errno);
    } else if (rename(dir, gone) != 0) {
        int e = errno;
        (void)rmdir(gone);
        st = e == ENOENT ? bo_error_set(err, BO_ERR_NOT_FOUND, "scene %.16s... is not stored", id)
                         : scene_store__io_error(err, "rename", dir, e);
    } else {
        st = scene_store__remove_tree(gone, err);
    }
    free(dir);
    free(gone);
    return st;
}
