/* The scene store (jobs/scene_store.h): raw .pov and tar / tar.gz uploads stored under
 * ROOT/<sha256>/, the same upload twice, the main-file rule, and malicious or broken tars
 * refused with the right status while nothing is left under ROOT (no id folder, no
 * .tmp-*) or next to it. The test tars are written here with libarchive's writer. */
#include "check.h"
#include "jobs/scene_store.h"
#include "jobs/sha256.h"
#include "temp_tree.h"

#include <archive.h>
#include <archive_entry.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

/* ---- temp folders and files ---- */

typedef struct fixture {
    char base[64];   /* /tmp/bo_scene_store_XXXXXX */
    char root[96];   /* base/store: the scene store */
    char upload[96]; /* base/upload.bin */
} fixture;

static void fixture_open(fixture *f) {
    (void)snprintf(f->base, sizeof f->base, "/tmp/bo_scene_store_XXXXXX");
    if (!mkdtemp(f->base)) {
        fprintf(stderr, "mkdtemp: %s\n", strerror(errno));
        abort();
    }
    (void)snprintf(f->root, sizeof f->root, "%s/store", f->base);
    (void)snprintf(f->upload, sizeof f->upload, "%s/upload.bin", f->base);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_store_open(f->root, &err), &err);
}

static void fixture_close(fixture *f) {
    (void)bo_test_remove_tree(f->base);
}

static void write_bytes(const char *path, const void *data, size_t n) {
    FILE *fp = fopen(path, "wb");
    if (!fp || fwrite(data, 1, n, fp) != n || fclose(fp) != 0) {
        fprintf(stderr, "cannot write %s\n", path);
        abort();
    }
}

/* The whole file, NUL-terminated, or NULL; *n its size. */
static char *read_bytes(const char *path, size_t *n) {
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        return NULL;
    }
    char *buf = NULL;
    size_t cap = 0, len = 0;
    for (;;) {
        if (len + 4096 + 1 > cap) {
            cap = 2 * (len + 4096 + 1);
            char *nb = realloc(buf, cap);
            if (!nb) {
                abort();
            }
            buf = nb;
        }
        size_t r = fread(buf + len, 1, 4096, fp);
        len += r;
        if (r < 4096) {
            break;
        }
    }
    (void)fclose(fp);
    buf[len] = '\0';
    if (n) {
        *n = len;
    }
    return buf;
}

static char *read_in(const char *dir, const char *rel) {
    char path[1024];
    (void)snprintf(path, sizeof path, "%s/%s", dir, rel);
    return read_bytes(path, NULL);
}

static int count_entries(const char *dir) {
    DIR *d = opendir(dir);
    if (!d) {
        return -1;
    }
    int n = 0;
    struct dirent *de;
    while ((de = readdir(d)) != NULL) {
        n += strcmp(de->d_name, ".") != 0 && strcmp(de->d_name, "..") != 0;
    }
    (void)closedir(d);
    return n;
}

static bool exists(const char *dir, const char *rel) {
    char path[1024];
    struct stat sb;
    (void)snprintf(path, sizeof path, "%s/%s", dir, rel);
    return lstat(path, &sb) == 0;
}

static void sha_of_file(const char *path, char hex[65]) {
    size_t n = 0;
    char *data = read_bytes(path, &n);
    if (!data) {
        abort();
    }
    job_sha256_hex(data, n, hex);
    free(data);
}

/* ---- test tars ---- */

enum { T_FILE, T_DIR, T_SYMLINK, T_HARDLINK, T_FIFO, T_CHR };

typedef struct tar_item {
    const char *name;
    int type;
    const char *data; /* T_FILE contents; NULL with size: size bytes of 'x' */
    size_t size;
    const char *link; /* T_SYMLINK, T_HARDLINK */
} tar_item;

#define FILE_ITEM(n, d)                                                                            \
    { (n), T_FILE, (d), 0, NULL }
#define DIR_ITEM(n)                                                                                \
    { (n), T_DIR, NULL, 0, NULL }

static void build_tar(const char *path, bool gz, const tar_item *items, size_t n) {
    struct archive *a = archive_write_new();
    if (!a || archive_write_set_format_pax_restricted(a) != ARCHIVE_OK ||
        (gz && archive_write_add_filter_gzip(a) != ARCHIVE_OK) ||
        archive_write_open_filename(a, path) != ARCHIVE_OK) {
        fprintf(stderr, "archive_write set-up: %s\n", a ? archive_error_string(a) : "nomem");
        abort();
    }
    for (size_t i = 0; i < n; ++i) {
        const tar_item *it = &items[i];
        struct archive_entry *e = archive_entry_new();
        archive_entry_set_pathname(e, it->name);
        archive_entry_set_mtime(e, 1700000000, 0);
        char *fill = NULL;
        const char *data = it->data;
        size_t size = 0;
        switch (it->type) {
            case T_FILE:
                size = data ? strlen(data) : it->size;
                if (!data) {
                    fill = malloc(size + 1);
                    memset(fill, 'x', size);
                    data = fill;
                }
                archive_entry_set_filetype(e, AE_IFREG);
                archive_entry_set_perm(e, 0644);
                archive_entry_set_size(e, (la_int64_t)size);
                break;
            case T_DIR:
                archive_entry_set_filetype(e, AE_IFDIR);
                archive_entry_set_perm(e, 0755);
                break;
            case T_SYMLINK:
                archive_entry_set_filetype(e, AE_IFLNK);
                archive_entry_set_perm(e, 0777);
                archive_entry_set_symlink(e, it->link);
                break;
            case T_HARDLINK:
                archive_entry_set_filetype(e, AE_IFREG);
                archive_entry_set_perm(e, 0644);
                archive_entry_set_hardlink(e, it->link);
                archive_entry_set_size(e, 0);
                break;
            case T_FIFO:
                archive_entry_set_filetype(e, AE_IFIFO);
                archive_entry_set_perm(e, 0644);
                break;
            case T_CHR:
                archive_entry_set_filetype(e, AE_IFCHR);
                archive_entry_set_perm(e, 0666);
                archive_entry_set_rdevmajor(e, 1);
                archive_entry_set_rdevminor(e, 3);
                break;
            default:
                abort();
        }
        if (archive_write_header(a, e) < ARCHIVE_WARN) {
            fprintf(stderr, "archive_write_header '%s': %s\n", it->name, archive_error_string(a));
            abort();
        }
        if (size > 0 && archive_write_data(a, data, size) != (la_ssize_t)size) {
            fprintf(stderr, "archive_write_data '%s': %s\n", it->name, archive_error_string(a));
            abort();
        }
        free(fill);
        archive_entry_free(e);
    }
    if (archive_write_close(a) != ARCHIVE_OK || archive_write_free(a) != ARCHIVE_OK) {
        abort();
    }
}

/* ---- raw .pov ---- */

static void test_raw_pov_stored(void) {
    fixture f;
    fixture_open(&f);
    const char *pov = "camera { location <0, 1, -3> look_at 0 }\nsphere { 0, 1 }\n";
    write_bytes(f.upload, pov, strlen(pov));
    char expect_id[65];
    job_sha256_hex(pov, strlen(pov), expect_id);

    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_POV, NULL, &info, &err), &err);
    CHECK_STR_EQ(info.id, expect_id);
    CHECK(!info.existed);
    CHECK_EQ(info.files, 1);
    CHECK_EQ(info.bytes, strlen(pov));
    CHECK_STR_EQ(info.main_file, "scene.pov");
    CHECK_EQ(access(f.upload, R_OK), 0); /* the upload is left in place */

    char path[512], expect_path[512];
    CHECK_OK(scene_store_main_path(f.root, info.id, path, sizeof path, &err), &err);
    (void)snprintf(expect_path, sizeof expect_path, "%s/%s/scene.pov", f.root, expect_id);
    CHECK_STR_EQ(path, expect_path);
    char *stored = read_bytes(path, NULL);
    CHECK_STR_EQ(stored, pov);
    free(stored);

    /* The same bytes again: the same scene, nothing written. */
    scene_store_info again;
    CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_POV, NULL, &again, &err), &err);
    CHECK(again.existed);
    CHECK_STR_EQ(again.id, expect_id);
    CHECK_EQ(again.files, 1);
    CHECK_EQ(again.bytes, strlen(pov));
    CHECK_STR_EQ(again.main_file, "scene.pov");
    CHECK_EQ(count_entries(f.root), 1);
    fixture_close(&f);
}

static void test_raw_pov_empty(void) {
    fixture f;
    fixture_open(&f);
    write_bytes(f.upload, "", 0);
    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(scene_store_put(f.root, f.upload, SCENE_UPLOAD_POV, NULL, &info, &err),
             BO_ERR_INVALID_ARG);
    CHECK_EQ(err.status, BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "empty");
    CHECK_EQ(count_entries(f.root), 0);
    CHECK_EQ(info.id[0], '\0');
    fixture_close(&f);
}

static void test_raw_pov_over_limit(void) {
    fixture f;
    fixture_open(&f);
    write_bytes(f.upload, "sphere { 0, 1 }\n", 16);
    scene_store_limits lim;
    scene_store_limits_defaults(&lim);
    CHECK_EQ(lim.max_entries, 1000);
    CHECK_EQ(lim.max_unpacked_bytes, 256u << 20);
    lim.max_unpacked_bytes = 10;
    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(scene_store_put(f.root, f.upload, SCENE_UPLOAD_POV, &lim, &info, &err), BO_ERR_LIMIT);
    CHECK_CONTAINS(err.message, "limit of 10");
    CHECK_EQ(count_entries(f.root), 0);
    fixture_close(&f);
}

static void test_missing_upload(void) {
    fixture f;
    fixture_open(&f);
    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(scene_store_put(f.root, f.upload, SCENE_UPLOAD_POV, NULL, &info, &err), BO_ERR_IO);
    CHECK_CONTAINS(err.message, f.upload);
    CHECK_EQ(err.saved_errno, ENOENT);
    fixture_close(&f);
}

/* ---- tars that are stored ---- */

static void test_tar_with_includes(void) {
    static const tar_item items[] = {
        FILE_ITEM("scene.pov", "#include \"inc/colors.inc\"\nsphere { 0, 1 }\n"),
        DIR_ITEM("inc/"),
        FILE_ITEM("inc/colors.inc", "#declare Red = rgb <1, 0, 0>;\n"),
        FILE_ITEM("inc/deep/shapes.inc", "#declare S = sphere { 0, 1 }\n"), /* no folder entry */
        FILE_ITEM("./textures//wood.inc", "// wood\n"),
        DIR_ITEM("./"),
    };
    for (int gz = 0; gz < 2; ++gz) {
        fixture f;
        fixture_open(&f);
        build_tar(f.upload, gz, items, sizeof items / sizeof items[0]);
        char expect_id[65];
        sha_of_file(f.upload, expect_id);

        scene_store_info info;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err), &err);
        CHECK_STR_EQ(info.id, expect_id);
        CHECK(!info.existed);
        CHECK_EQ(info.files, 4);
        size_t bytes = 0;
        for (size_t i = 0; i < sizeof items / sizeof items[0]; ++i) {
            bytes += items[i].data ? strlen(items[i].data) : 0;
        }
        CHECK_EQ(info.bytes, bytes);
        CHECK_STR_EQ(info.main_file, "scene.pov");

        char dir[256];
        (void)snprintf(dir, sizeof dir, "%s/%s", f.root, info.id);
        char *s = read_in(dir, "inc/deep/shapes.inc");
        CHECK_STR_EQ(s, items[3].data);
        free(s);
        s = read_in(dir, "textures/wood.inc");
        CHECK_STR_EQ(s, "// wood\n");
        free(s);
        /* The tar's modes are not kept: ours are. */
        struct stat sb;
        char p[512];
        (void)snprintf(p, sizeof p, "%s/scene.pov", dir);
        CHECK_EQ(stat(p, &sb), 0);
        CHECK_EQ(sb.st_mode & 07022, 0);

        scene_store_info again;
        CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &again, &err), &err);
        CHECK(again.existed);
        CHECK_STR_EQ(again.id, expect_id);
        CHECK_EQ(again.files, 4);
        CHECK_EQ(again.bytes, bytes);
        CHECK_STR_EQ(again.main_file, "scene.pov");
        CHECK_EQ(count_entries(f.root), 1);
        fixture_close(&f);
    }
}

static void test_tar_gz_wrapping_folder(void) {
    static const tar_item items[] = {
        DIR_ITEM("room/"),
        FILE_ITEM("room/room.pov", "#include \"inc/walls.inc\"\n"),
        FILE_ITEM("room/inc/walls.inc", "// walls\n"),
    };
    fixture f;
    fixture_open(&f);
    build_tar(f.upload, true, items, 3);
    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err), &err);
    CHECK_STR_EQ(info.main_file, "room/room.pov");
    CHECK_EQ(info.files, 2);
    char path[512], expect[512];
    CHECK_OK(scene_store_main_path(f.root, info.id, path, sizeof path, &err), &err);
    (void)snprintf(expect, sizeof expect, "%s/%s/room/room.pov", f.root, info.id);
    CHECK_STR_EQ(path, expect);
    fixture_close(&f);
}

/* Several .pov at the top: scene.pov wins, else main.pov. */
static void test_main_file_choice(void) {
    static const tar_item with_main[] = {
        FILE_ITEM("a.pov", "// a\n"),
        FILE_ITEM("main.pov", "// main\n"),
        FILE_ITEM("sub/only.pov", "// not top level\n"),
    };
    static const tar_item with_scene[] = {
        FILE_ITEM("main.pov", "// main\n"),
        FILE_ITEM("scene.pov", "// scene\n"),
        FILE_ITEM("z.POV", "// z\n"),
    };
    static const tar_item upper_case[] = {FILE_ITEM("Room.POV", "// r\n"), DIR_ITEM("inc/")};
    struct {
        const tar_item *items;
        size_t n;
        const char *main;
    } cases[] = {
        {with_main, 3, "main.pov"}, {with_scene, 3, "scene.pov"}, {upper_case, 2, "Room.POV"}};
    for (size_t i = 0; i < 3; ++i) {
        fixture f;
        fixture_open(&f);
        build_tar(f.upload, false, cases[i].items, cases[i].n);
        scene_store_info info;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err), &err);
        CHECK_STR_EQ(info.main_file, cases[i].main);
        fixture_close(&f);
    }
}

/* ---- tars that are refused ---- */

/* Puts the tar (fresh store) and checks the status, a part of the message, that nothing
 * is left under ROOT and that nothing appeared next to it. */
static void check_refused(const char *label, const tar_item *items, size_t n, bool gz,
                          const scene_store_limits *lim, bo_status expect, const char *msg) {
    fixture f;
    fixture_open(&f);
    build_tar(f.upload, gz, items, n);
    scene_store_info info;
    memset(&info, 0x55, sizeof info);
    bo_error err;
    bo_error_clear(&err);
    bo_status st = scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, lim, &info, &err);
    if (st != expect || !strstr(err.message, msg)) {
        fprintf(stderr, "case %s: status %s, message \"%s\"\n", label, bo_status_name(st),
                err.message);
    }
    CHECK_EQ(st, expect);
    CHECK_EQ(err.status, expect);
    CHECK_CONTAINS(err.message, msg);
    CHECK_EQ(count_entries(f.root), 0); /* no id folder, no .tmp-* */
    CHECK_EQ(count_entries(f.base), 2); /* store/ and upload.bin: nothing escaped */
    CHECK_EQ(info.id[0], '\0');
    CHECK(!info.existed);
    fixture_close(&f);
}

static void test_refuse_dotdot(void) {
    static const tar_item up[] = {FILE_ITEM("scene.pov", "// ok\n"), FILE_ITEM("../x", "evil\n")};
    check_refused("../x", up, 2, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 2 '../x': '..' components are not allowed");
    static const tar_item mid[] = {FILE_ITEM("a/../../x", "evil\n")};
    check_refused("a/../../x", mid, 1, true, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 1 'a/../../x': '..' components are not allowed");
    static const tar_item pw[] = {FILE_ITEM("x/../../etc/passwd", "evil\n")};
    check_refused("x/../../etc/passwd", pw, 1, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 1 'x/../../etc/passwd': '..' components are not allowed");
    static const tar_item dir[] = {DIR_ITEM("inc/.."), FILE_ITEM("scene.pov", "// ok\n")};
    check_refused("inc/..", dir, 2, false, NULL, BO_ERR_INVALID_ARG, "'..' components");
}

static void test_refuse_absolute(void) {
    static const tar_item items[] = {FILE_ITEM("/etc/passwd", "root::0:0::/:/bin/sh\n")};
    check_refused("/etc/passwd", items, 1, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 1 '/etc/passwd': absolute paths are not allowed");
}

static void test_refuse_links(void) {
    static const tar_item sym[] = {
        FILE_ITEM("scene.pov", "// ok\n"),
        {"passwd", T_SYMLINK, NULL, 0, "/etc/passwd"},
    };
    check_refused("symlink", sym, 2, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 2 'passwd': symbolic links are not allowed (-> '/etc/passwd')");
    static const tar_item up[] = {
        {"inc", T_SYMLINK, NULL, 0, ".."},
        FILE_ITEM("inc/evil.pov", "// escapes\n"),
    };
    check_refused("inc -> ..", up, 2, true, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 1 'inc': symbolic links are not allowed (-> '..')");
    static const tar_item hard[] = {
        FILE_ITEM("scene.pov", "// ok\n"),
        {"pw", T_HARDLINK, NULL, 0, "/etc/passwd"},
    };
    check_refused("hardlink", hard, 2, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 2 'pw': hard links are not allowed (-> '/etc/passwd')");
    static const tar_item hard_in[] = {
        FILE_ITEM("scene.pov", "// ok\n"),
        {"copy.pov", T_HARDLINK, NULL, 0, "scene.pov"},
    };
    check_refused("hardlink inside", hard_in, 2, false, NULL, BO_ERR_INVALID_ARG,
                  "hard links are not allowed");
}

static void test_refuse_special_files(void) {
    static const tar_item fifo[] = {FILE_ITEM("scene.pov", "// ok\n"),
                                    {"f", T_FIFO, NULL, 0, NULL}};
    check_refused("fifo", fifo, 2, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 2 'f': fifos are not allowed");
    static const tar_item dev[] = {{"null", T_CHR, NULL, 0, NULL}};
    check_refused("device", dev, 1, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 1 'null': device entries are not allowed");
}

static void test_refuse_control_characters(void) {
    static const tar_item items[] = {FILE_ITEM("a\nb.pov", "// x\n")};
    check_refused("control", items, 1, false, NULL, BO_ERR_INVALID_ARG,
                  "tar entry 1 'a\\x0ab.pov': control characters in names are not allowed");
}

static void test_refuse_too_many_entries(void) {
    static const tar_item items[] = {
        FILE_ITEM("scene.pov", "// 1\n"), FILE_ITEM("a.inc", "// 2\n"),
        FILE_ITEM("b.inc", "// 3\n"),     FILE_ITEM("c.inc", "// 4\n"),
        FILE_ITEM("d.inc", "// 5\n"),     FILE_ITEM("e.inc", "// 6\n"),
    };
    scene_store_limits lim;
    scene_store_limits_defaults(&lim);
    lim.max_entries = 5;
    check_refused("entries", items, 6, false, &lim, BO_ERR_LIMIT,
                  "tar entry 6 'e.inc': the tar has more than 5 entries");
    /* Five is fine. */
    fixture f;
    fixture_open(&f);
    build_tar(f.upload, false, items, 5);
    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, &lim, &info, &err), &err);
    CHECK_EQ(info.files, 5);
    fixture_close(&f);
}

static void test_refuse_too_large(void) {
    static const tar_item items[] = {
        FILE_ITEM("scene.pov", "// ok\n"),
        {"big.inc", T_FILE, NULL, 2000, NULL},
    };
    scene_store_limits lim;
    scene_store_limits_defaults(&lim);
    lim.max_unpacked_bytes = 1000;
    check_refused("size", items, 2, false, &lim, BO_ERR_LIMIT,
                  "tar entry 2 'big.inc': the unpacked files would exceed the limit of 1000 bytes");
    check_refused("size gz", items, 2, true, &lim, BO_ERR_LIMIT, "limit of 1000 bytes");
    /* Several files adding up past the limit. */
    static const tar_item many[] = {
        {"scene.pov", T_FILE, NULL, 400, NULL},
        {"a.inc", T_FILE, NULL, 400, NULL},
        {"b.inc", T_FILE, NULL, 400, NULL},
    };
    check_refused("size sum", many, 3, false, &lim, BO_ERR_LIMIT, "tar entry 3 'b.inc'");
}

static void test_refuse_main_file(void) {
    static const tar_item none[] = {
        FILE_ITEM("readme.txt", "no scene here\n"),
        FILE_ITEM("inc/a.pov", "// not top level\n"),
    };
    check_refused("no .pov", none, 2, false, NULL, BO_ERR_INVALID_ARG,
                  "no .pov file at the top level of the scene; found: inc/, readme.txt");
    static const tar_item two[] = {FILE_ITEM("b.pov", "// b\n"), FILE_ITEM("a.pov", "// a\n")};
    check_refused("two .pov", two, 2, true, NULL, BO_ERR_INVALID_ARG,
                  "2 .pov files at the top level of the scene and none is scene.pov or main.pov: "
                  "a.pov, b.pov");
    static const tar_item wrapped[] = {
        FILE_ITEM("room/a.pov", "// a\n"),
        FILE_ITEM("room/b.pov", "// b\n"),
    };
    check_refused("two .pov wrapped", wrapped, 2, false, NULL, BO_ERR_INVALID_ARG,
                  "(inside 'room/') and none is scene.pov or main.pov: a.pov, b.pov");
    static const tar_item empty[] = {DIR_ITEM("./")};
    check_refused("empty", empty, 1, false, NULL, BO_ERR_INVALID_ARG,
                  "no .pov file at the top level of the scene; found: nothing");
}

/* Not a tar, a gzip header followed by garbage, a tar cut short, an empty upload. */
static void test_broken_uploads(void) {
    fixture f;
    fixture_open(&f);
    scene_store_info info;
    bo_error err;

    static const unsigned char gz_garbage[] = {
        0x1f, 0x8b, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x03, 'n',  'o',  't',  ' ',
        'd',  'e',  'f',  'l',  'a',  't',  'e',  ' ',  'd',  'a',  't',  'a',  0xff, 0xfe,
        0x00, 0x12, 0x34, 0x56, 0x78, 0x9a, 0xbc, 0xde, 0xf0, 0x0f, 0xed, 0xcb,
    };
    write_bytes(f.upload, gz_garbage, sizeof gz_garbage);
    bo_error_clear(&err);
    CHECK_EQ(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err),
             BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "tar entry 1");
    CHECK_EQ(count_entries(f.root), 0);

    const char *pov = "sphere { 0, 1 }\n";
    write_bytes(f.upload, pov, strlen(pov));
    bo_error_clear(&err);
    CHECK_EQ(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err),
             BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "not a readable tar or tar.gz");
    CHECK_EQ(count_entries(f.root), 0);

    write_bytes(f.upload, "", 0);
    bo_error_clear(&err);
    CHECK_EQ(scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err),
             BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "empty");

    /* A real tar.gz and a real tar, cut in the middle of the file data. */
    static const tar_item items[] = {
        FILE_ITEM("scene.pov", "// ok\n"),
        {"big.inc", T_FILE, NULL, 50000, NULL},
    };
    for (int gz = 0; gz < 2; ++gz) {
        build_tar(f.upload, gz, items, 2);
        size_t n = 0;
        char *bytes = read_bytes(f.upload, &n);
        CHECK(bytes != NULL);
        write_bytes(f.upload, bytes, gz ? n / 2 : 512 * 3 + 20000);
        free(bytes);
        bo_error_clear(&err);
        bo_status st = scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err);
        CHECK_EQ(st, BO_ERR_INVALID_ARG);
        CHECK_CONTAINS(err.message, "tar entry");
        CHECK_EQ(count_entries(f.root), 0);
    }
    fixture_close(&f);
}

/* ---- main_path and open ---- */

static void test_main_path_ids(void) {
    fixture f;
    fixture_open(&f);
    char buf[512];
    bo_error err;
    const char *bad[] = {
        "",
        "abc",
        "../../../../etc/passwd",
        "E3B0C44298FC1C149AFBF4C8996FB92427AE41E4649B934CA495991B7852B855",
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b85",
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b8555",
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b85/",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        bo_error_clear(&err);
        CHECK_EQ(scene_store_main_path(f.root, bad[i], buf, sizeof buf, &err), BO_ERR_INVALID_ARG);
        CHECK_CONTAINS(err.message, "malformed scene id");
        CHECK_EQ(buf[0], '\0');
    }
    bo_error_clear(&err);
    CHECK_EQ(scene_store_main_path(f.root, NULL, buf, sizeof buf, &err), BO_ERR_INVALID_ARG);

    const char *missing = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855";
    bo_error_clear(&err);
    CHECK_EQ(scene_store_main_path(f.root, missing, buf, sizeof buf, &err), BO_ERR_NOT_FOUND);
    CHECK_CONTAINS(err.message, missing);

    /* A stored scene and a buffer too small for its path. */
    write_bytes(f.upload, "// x\n", 5);
    scene_store_info info;
    bo_error_clear(&err);
    CHECK_OK(scene_store_put(f.root, f.upload, SCENE_UPLOAD_POV, NULL, &info, &err), &err);
    char small[16];
    bo_error_clear(&err);
    CHECK_EQ(scene_store_main_path(f.root, info.id, small, sizeof small, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "too small");
    CHECK_EQ(small[0], '\0');
    fixture_close(&f);
}

static void test_open_removes_stale_temps(void) {
    fixture f;
    fixture_open(&f);
    char p[512];
    /* ROOT/.tmp-x/ with a half-extracted tree, an id folder to keep, and a symbolic link
     * named .tmp-link to a folder outside that must survive (the link goes, not its
     * target's contents). */
    (void)snprintf(p, sizeof p, "%s/.tmp-x/inc/deep", f.root);
    char mk[512];
    (void)snprintf(mk, sizeof mk, "%s/.tmp-x", f.root);
    CHECK_EQ(mkdir(mk, 0755), 0);
    (void)snprintf(mk, sizeof mk, "%s/.tmp-x/inc", f.root);
    CHECK_EQ(mkdir(mk, 0755), 0);
    CHECK_EQ(mkdir(p, 0755), 0);
    (void)snprintf(p, sizeof p, "%s/.tmp-x/inc/deep/half.inc", f.root);
    write_bytes(p, "// half\n", 8);
    (void)snprintf(p, sizeof p, "%s/.tmp-x/scene.pov", f.root);
    write_bytes(p, "// half\n", 8);
    (void)snprintf(p, sizeof p, "%s/keep", f.root);
    CHECK_EQ(mkdir(p, 0755), 0);
    (void)snprintf(p, sizeof p, "%s/outside", f.base);
    CHECK_EQ(mkdir(p, 0755), 0);
    (void)snprintf(p, sizeof p, "%s/outside/precious", f.base);
    write_bytes(p, "keep me\n", 8);
    (void)snprintf(p, sizeof p, "%s/outside", f.base);
    (void)snprintf(mk, sizeof mk, "%s/.tmp-link", f.root);
    CHECK_EQ(symlink(p, mk), 0);

    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_store_open(f.root, &err), &err);
    CHECK(!exists(f.root, ".tmp-x"));
    CHECK(!exists(f.root, ".tmp-link"));
    CHECK(exists(f.root, "keep"));
    CHECK_EQ(count_entries(f.root), 1);
    CHECK(exists(f.base, "outside/precious"));
    fixture_close(&f);
}

static void test_open_creates_root(void) {
    fixture f;
    fixture_open(&f);
    char root[256];
    (void)snprintf(root, sizeof root, "%s/a/b/scenes", f.base);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_store_open(root, &err), &err);
    CHECK_EQ(count_entries(root), 0);
    CHECK_OK(scene_store_open(root, &err), &err); /* again: nothing to do */

    /* A file where the root should be. */
    char file_root[256];
    (void)snprintf(file_root, sizeof file_root, "%s/upload.bin", f.base);
    write_bytes(file_root, "x", 1);
    bo_error_clear(&err);
    CHECK_EQ(scene_store_open(file_root, &err), BO_ERR_IO);
    CHECK_CONTAINS(err.message, file_root);

    /* put into a root that does not exist says which folder. */
    char none[256];
    (void)snprintf(none, sizeof none, "%s/no/such/root", f.base);
    scene_store_info info;
    bo_error_clear(&err);
    CHECK_EQ(scene_store_put(none, file_root, SCENE_UPLOAD_POV, NULL, &info, &err), BO_ERR_IO);
    CHECK_CONTAINS(err.message, none);
    fixture_close(&f);
}

/* ROOT reached through a symbolic link still works (the store resolves it). */
static void test_root_through_symlink(void) {
    fixture f;
    fixture_open(&f);
    char link[256];
    (void)snprintf(link, sizeof link, "%s/via", f.base);
    CHECK_EQ(symlink(f.root, link), 0);
    static const tar_item items[] = {FILE_ITEM("scene.pov", "// ok\n"), FILE_ITEM("i/a.inc", "x")};
    char tar[256];
    (void)snprintf(tar, sizeof tar, "%s/up.tar", f.base);
    build_tar(tar, false, items, 2);
    scene_store_info info;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_store_put(link, tar, SCENE_UPLOAD_TAR, NULL, &info, &err), &err);
    CHECK_EQ(info.files, 2);
    CHECK_EQ(count_entries(f.root), 1);
    fixture_close(&f);
}

/* Four processes put the same tar at once, started together: exactly one stores it, the
 * others say existed (found before extracting, or beaten at the rename), and neither a
 * second copy nor a .tmp-* is left. */
static void test_concurrent_puts(void) {
    enum { N_FILES = 300, N_PROCS = 4 };
    fixture f;
    fixture_open(&f);
    static tar_item items[N_FILES];
    static char names[N_FILES][32];
    for (int i = 0; i < N_FILES; ++i) {
        (void)snprintf(names[i], sizeof names[i], i ? "inc/f%03d.inc" : "scene.pov", i);
        items[i] = (tar_item){names[i], T_FILE, NULL, 1000, NULL};
    }
    build_tar(f.upload, false, items, N_FILES);
    int go[2];
    CHECK_EQ(pipe(go), 0);
    pid_t pids[N_PROCS];
    for (int k = 0; k < N_PROCS; ++k) {
        pids[k] = fork();
        if (pids[k] == 0) {
            char c;
            (void)close(go[1]);
            (void)!read(go[0], &c, 1); /* returns 0 when the parent closes its end */
            scene_store_info info;
            bo_error err;
            bo_error_clear(&err);
            bo_status st = scene_store_put(f.root, f.upload, SCENE_UPLOAD_TAR, NULL, &info, &err);
            if (st != BO_OK) {
                fprintf(stderr, "child %d: %s\n", k, err.message);
            }
            _exit(st != BO_OK ? 2 : info.existed ? 1 : 0);
        }
        CHECK_GT(pids[k], 0);
    }
    (void)close(go[0]);
    (void)close(go[1]);
    int n_new = 0, n_existed = 0;
    for (int k = 0; k < N_PROCS; ++k) {
        int ws = 0;
        CHECK_EQ(waitpid(pids[k], &ws, 0), pids[k]);
        int code = WIFEXITED(ws) ? WEXITSTATUS(ws) : -1;
        n_new += code == 0;
        n_existed += code == 1;
    }
    CHECK_EQ(n_new, 1);
    CHECK_EQ(n_existed, N_PROCS - 1);
    CHECK_EQ(count_entries(f.root), 1);
    char expect_id[65];
    sha_of_file(f.upload, expect_id);
    CHECK(exists(f.root, expect_id));
    fixture_close(&f);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_raw_pov_stored),          BO_TEST(test_raw_pov_empty),
        BO_TEST(test_raw_pov_over_limit),      BO_TEST(test_missing_upload),
        BO_TEST(test_tar_with_includes),       BO_TEST(test_tar_gz_wrapping_folder),
        BO_TEST(test_main_file_choice),        BO_TEST(test_refuse_dotdot),
        BO_TEST(test_refuse_absolute),         BO_TEST(test_refuse_links),
        BO_TEST(test_refuse_special_files),    BO_TEST(test_refuse_control_characters),
        BO_TEST(test_refuse_too_many_entries), BO_TEST(test_refuse_too_large),
        BO_TEST(test_refuse_main_file),        BO_TEST(test_broken_uploads),
        BO_TEST(test_main_path_ids),           BO_TEST(test_open_removes_stale_temps),
        BO_TEST(test_open_creates_root),       BO_TEST(test_root_through_symlink),
        BO_TEST(test_concurrent_puts),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
