/* Fuzz target: the checks on uploaded tars, through scene_store_put(SCENE_UPLOAD_TAR).
 *
 * Each input is written to a file and stored into a scene store. Everything lives in one
 * folder per process, made on the first call ($TMPDIR, else /dev/shm, so the store's
 * fsyncs cost nothing) and removed at exit or at a failed invariant (only a sanitizer's
 * report, which exits from inside the code, leaves it behind):
 *   BASE/upload            the input bytes
 *   BASE/d1/d2/d3/root/    the store's ROOT, three levels down so that an entry
 *                          escaping by up to four ".." is seen (BASE/, d1/, d2/, d3/
 *                          must hold nothing else)
 * Input that is not gzip (1f 8b) gets the checksum of every ustar header block fixed up
 * before it is written: libarchive is not instrumented, so the fuzzer could not learn a
 * checksum and would never get a mutated header past it. The stored id is the hash of
 * the bytes written.
 *
 * Invariants checked:
 *   - success: the id is the SHA-256 of the upload; ROOT holds exactly ROOT/<id>/, a
 *     folder; under it are only folders and regular files (no symbolic link, no hard
 *     link, no device, no set-id bit), as many files and bytes as the put reported; the
 *     main file is a relative .pov without ".." and is a regular file;
 *     scene_store_main_path names it; a second put of the same bytes says `existed`
 *     with the same description.
 *   - failure: INVALID_ARG or LIMIT (the upload's fault: 422/413, never a 500) with a
 *     message and a zeroed info; ROOT holds nothing but .tmp-* folders, and after
 *     scene_store_open nothing at all.
 * ROOT is emptied after every input. Limits are small (32 entries, 256 KiB) so that
 * the limit paths are reachable and runs stay fast. */
#include "jobs/scene_store.h"
#include "jobs/sha256.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define PATH_SIZE 4096

typedef struct sandbox {
    char base[PATH_SIZE];
    char upload[PATH_SIZE];
    char levels[3][PATH_SIZE]; /* d1, d1/d2, d1/d2/d3 */
    char root[PATH_SIZE];      /* canonical, as the store names its paths */
} sandbox;

static sandbox box; /* the per-process folder, set up once */
static bool box_ready;

static void box_remove(void);

static void fail(const char *what, const char *detail) {
    static bool failing;
    fprintf(stderr, "fuzz_scene_tar: %s\n  %s\n", what, detail ? detail : "");
    if (!failing) { /* the input reproduces the state: leave no sandbox behind */
        failing = true;
        box_remove();
    }
    abort(); /* a crash is what the fuzzer reports */
}

static void must(bool cond, const char *what, const char *detail) {
    if (!cond) {
        fail(what, detail);
    }
}

/* a/b into out[size]; a path that does not fit is a failure of the harness, not a cut. */
static void path_join(char *out, size_t size, const char *a, const char *b) {
    int n = snprintf(out, size, "%s/%s", a, b);
    if (n < 0 || (size_t)n >= size) {
        fail("a sandbox path does not fit", a);
    }
}

static int remove_one(const char *path, const struct stat *sb, int flag, struct FTW *ftw) {
    (void)sb;
    (void)ftw;
    int r = flag == FTW_DP ? rmdir(path) : unlink(path);
    if (r != 0 && errno != ENOENT) {
        fprintf(stderr, "fuzz_scene_tar: cannot remove %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

/* rm -rf path, never following a symbolic link. */
static void remove_tree(const char *path) {
    struct stat sb;
    if (lstat(path, &sb) != 0) {
        return;
    }
    if (nftw(path, remove_one, 16, FTW_DEPTH | FTW_PHYS) != 0) {
        fail("cannot clean up", path);
    }
}

static void box_remove(void) {
    if (box_ready) {
        remove_tree(box.base);
    }
}

static void box_setup(void) {
    const char *tmp = getenv("TMPDIR");
    struct stat sb;
    if (!tmp || !tmp[0]) {
        tmp = stat("/dev/shm", &sb) == 0 && access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    }
    char templ[PATH_SIZE];
    path_join(templ, sizeof templ, tmp, "bo_fuzz_scene_tar.XXXXXX");
    char *made = mkdtemp(templ);
    char *real = made ? realpath(made, NULL) : NULL;
    if (!real) {
        fail("cannot make the sandbox folder", templ);
    }
    size_t n_real = strlen(real);
    if (n_real >= sizeof box.base) {
        fail("the sandbox folder name is too long", real);
    }
    memcpy(box.base, real, n_real + 1);
    free(real);
    box_ready = true;
    (void)atexit(box_remove);
    path_join(box.upload, sizeof box.upload, box.base, "upload");
    static const char *const level_names[] = {"d1", "d2", "d3"};
    const char *prev = box.base;
    for (int i = 0; i < 3; i++) {
        path_join(box.levels[i], sizeof box.levels[i], prev, level_names[i]);
        must(mkdir(box.levels[i], 0755) == 0, "cannot make a sandbox level", box.levels[i]);
        prev = box.levels[i];
    }
    path_join(box.root, sizeof box.root, prev, "root");
    bo_error err;
    bo_error_clear(&err);
    must(scene_store_open(box.root, &err) == BO_OK, "scene_store_open failed", err.message);
}

/* How many names dir holds (besides "." and ".."); the first one read into first, and
 * how many start with ".tmp-" into *n_tmp. */
static size_t list_dir(const char *dir, char first[256] /* out */, size_t *n_tmp /* out */) {
    DIR *d = opendir(dir);
    if (!d) {
        fail("cannot list", dir);
    }
    size_t n = 0;
    *n_tmp = 0;
    first[0] = '\0';
    struct dirent *de;
    while ((de = readdir(d)) != NULL) {
        if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0) {
            continue;
        }
        if (n == 0) {
            (void)snprintf(first, 256, "%s", de->d_name);
        }
        n++;
        *n_tmp += strncmp(de->d_name, ".tmp-", 5) == 0;
    }
    (void)closedir(d);
    return n;
}

/* BASE holds upload and d1; d1 holds d2; d2 holds d3; d3 holds root. */
static void check_no_escape(void) {
    static const char *const want[] = {"d2", "d3", "root"};
    char first[256];
    size_t n_tmp;
    size_t n = list_dir(box.base, first, &n_tmp);
    must(n == 2, "something was written next to the store's parent folders", first);
    for (int i = 0; i < 3; i++) {
        n = list_dir(box.levels[i], first, &n_tmp);
        must(n == 1 && strcmp(first, want[i]) == 0, "something was written outside ROOT",
             box.levels[i]);
    }
}

/* Writes the bytes to fill the upload file. */
static void write_upload(const uint8_t *data, size_t size) {
    int fd = open(box.upload, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    must(fd >= 0, "cannot create the upload file", box.upload);
    while (size > 0) {
        ssize_t w = write(fd, data, size);
        must(w > 0, "cannot write the upload file", box.upload);
        data += w;
        size -= (size_t)w;
    }
    must(close(fd) == 0, "cannot close the upload file", box.upload);
}

/* Sets the checksum of every 512-byte block that carries the ustar magic at 257. */
static void fix_checksums(uint8_t *p, size_t size) {
    for (size_t at = 0; at + 512 <= size; at += 512) {
        uint8_t *h = p + at;
        if (memcmp(h + 257, "ustar", 5) != 0) {
            continue;
        }
        memset(h + 148, ' ', 8);
        unsigned sum = 0;
        for (int i = 0; i < 512; i++) {
            sum += h[i];
        }
        char field[9];
        (void)snprintf(field, sizeof field, "%06o", sum & 0777777u);
        memcpy(h + 148, field, 6);
        h[154] = '\0';
        h[155] = ' ';
    }
}

typedef struct tree_count {
    uint32_t files;
    uint64_t bytes;
} tree_count;

static tree_count counted;
static const char *bad_entry;

static int check_one(const char *path, const struct stat *sb, int flag, struct FTW *ftw) {
    (void)ftw;
    if (flag == FTW_SL || flag == FTW_SLN || S_ISLNK(sb->st_mode)) {
        bad_entry = "a symbolic link was stored";
    } else if (flag == FTW_NS || flag == FTW_DNR) {
        bad_entry = "an entry cannot be read";
    } else if (S_ISREG(sb->st_mode)) {
        if (sb->st_nlink != 1) {
            bad_entry = "a stored file has another link";
        }
        counted.files += 1;
        counted.bytes += (uint64_t)sb->st_size;
    } else if (!S_ISDIR(sb->st_mode)) {
        bad_entry = "something other than a file or a folder was stored";
    }
    if (!bad_entry && (sb->st_mode & (S_ISUID | S_ISGID | S_ISVTX)) != 0) {
        bad_entry = "a set-id or sticky bit was stored";
    }
    if (bad_entry) {
        fprintf(stderr, "fuzz_scene_tar: %s: %s\n", bad_entry, path);
        return 1;
    }
    return 0;
}

static bool has_dotdot(const char *name) {
    for (const char *c = name; *c;) {
        size_t n = strcspn(c, "/");
        if (n == 2 && c[0] == '.' && c[1] == '.') {
            return true;
        }
        c += n;
        c += *c == '/';
    }
    return false;
}

static void check_stored(const scene_store_info *info, const char *want_id,
                         const scene_store_limits *lim) {
    must(strcmp(info->id, want_id) == 0, "the id is not the SHA-256 of the upload", info->id);
    must(!info->existed, "a fresh store says existed", info->id);
    char first[256];
    size_t n_tmp;
    size_t n = list_dir(box.root, first, &n_tmp);
    must(n == 1 && strcmp(first, info->id) == 0, "ROOT holds more than the scene", first);
    char dir[PATH_SIZE];
    path_join(dir, sizeof dir, box.root, info->id);
    struct stat sb;
    must(lstat(dir, &sb) == 0 && S_ISDIR(sb.st_mode), "the scene is not a folder", dir);
    counted.files = 0;
    counted.bytes = 0;
    bad_entry = NULL;
    must(nftw(dir, check_one, 16, FTW_PHYS) == 0 && !bad_entry, "bad stored tree",
         bad_entry ? bad_entry : dir);
    must(counted.files == info->files && counted.bytes == info->bytes && info->files >= 1,
         "files or bytes differ from what was stored", dir);
    const char *m = info->main_file;
    size_t mn = strlen(m);
    must(mn >= 5 && strcasecmp(m + mn - 4, ".pov") == 0 && m[0] != '/' && !has_dotdot(m),
         "the main file is not a relative .pov", m);
    char main_path[PATH_SIZE];
    path_join(main_path, sizeof main_path, dir, m);
    must(lstat(main_path, &sb) == 0 && S_ISREG(sb.st_mode), "the main file is not a file",
         main_path);
    char got[PATH_SIZE];
    bo_error err;
    bo_error_clear(&err);
    must(scene_store_main_path(box.root, info->id, got, sizeof got, &err) == BO_OK &&
             strcmp(got, main_path) == 0,
         "scene_store_main_path names another file", got);
    scene_store_info again;
    bo_error_clear(&err);
    must(scene_store_put(box.root, box.upload, SCENE_UPLOAD_TAR, lim, &again, &err) == BO_OK,
         "the second put of a stored scene failed", err.message);
    must(again.existed && strcmp(again.id, info->id) == 0 && again.files == info->files &&
             again.bytes == info->bytes && strcmp(again.main_file, info->main_file) == 0,
         "the second put describes the scene differently", again.main_file);
    remove_tree(dir);
}

static void check_refused(bo_status st, const bo_error *err, const scene_store_info *info) {
    if (st != BO_ERR_INVALID_ARG && st != BO_ERR_LIMIT) {
        fprintf(stderr, "fuzz_scene_tar: status %s\n", bo_status_name(st));
        fail("a bad upload failed with a status that is not the upload's fault", err->message);
    }
    must(err->status == st && err->message[0] != '\0', "a refusal without a message", err->message);
    must(info->id[0] == '\0' && info->files == 0 && info->main_file[0] == '\0',
         "a refusal left a description", info->id);
    char first[256];
    size_t n_tmp;
    size_t n = list_dir(box.root, first, &n_tmp);
    must(n == n_tmp, "a refused upload left something other than .tmp-* in ROOT", first);
    if (n > 0) {
        bo_error e2;
        bo_error_clear(&e2);
        must(scene_store_open(box.root, &e2) == BO_OK, "scene_store_open failed", e2.message);
        must(list_dir(box.root, first, &n_tmp) == 0, "scene_store_open left .tmp-*", first);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (!box_ready) {
        box_setup();
    }
    uint8_t *bytes = malloc(size ? size : 1);
    if (!bytes) {
        return 0;
    }
    memcpy(bytes, data, size);
    if (!(size >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b)) {
        fix_checksums(bytes, size);
    }
    write_upload(bytes, size);
    char want_id[65];
    job_sha256_hex(bytes, size, want_id);
    free(bytes);

    scene_store_limits lim;
    scene_store_limits_defaults(&lim);
    lim.max_entries = 32;
    lim.max_unpacked_bytes = 256 << 10;
    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = scene_store_put(box.root, box.upload, SCENE_UPLOAD_TAR, &lim, &info, &err);
    if (st == BO_OK) {
        must(err.status == BO_OK, "success with an error set", err.message);
        check_stored(&info, want_id, &lim);
    } else {
        check_refused(st, &err, &info);
    }
    check_no_escape();
    char first[256];
    size_t n_tmp;
    must(list_dir(box.root, first, &n_tmp) == 0, "ROOT is not empty after the input", first);
    return 0;
}
