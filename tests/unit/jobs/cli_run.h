/* Helpers for the tests that run the bvhopt program as a child process (posix_spawn)
 * with stdout and stderr captured to files in a mkdtemp folder: run, expect one
 * "bvhopt: " line, parse the JSON report. Include after check.h. */
#ifndef BO_TEST_CLI_RUN_H
#define BO_TEST_CLI_RUN_H

#include "check.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <spawn.h>
#include <stdbool.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

#define BUNNY_TRIANGLES  3674
#define MAX_OUTPUT_BYTES (1 << 20)

/* The bundled scene, as `bvhopt main` uses it by default. */
static const char *const bunny = BO_SOURCE_DIR "/scenes/files/bunny_npm.obj.gz";

static char tmp_dir[256];
static char out_path[512], err_path[512];

typedef struct run_result {
    int status; /* exit status; -1 when the child did not exit normally */
    char *out;  /* stdout, NUL-terminated (owned) */
    char *err;  /* stderr */
} run_result;

static inline char *slurp(const char *path) {
    char *buf = calloc(1, MAX_OUTPUT_BYTES + 1);
    FILE *f = fopen(path, "rb");
    if (buf && f) {
        size_t n = fread(buf, 1, MAX_OUTPUT_BYTES, f);
        buf[n] = '\0';
    }
    if (f) {
        fclose(f);
    }
    return buf;
}

/* Runs bvhopt with args (NULL-terminated, without the program name). */
static inline run_result run_bvhopt(const char *const *args) {
    run_result r = {-1, NULL, NULL};
    char *argv[32];
    int n = 0;
    argv[n++] = (char *)BO_BVHOPT_PATH;
    for (; args[n - 1] && n < 31; ++n) {
        argv[n] = (char *)args[n - 1];
    }
    argv[n] = NULL;

    posix_spawn_file_actions_t fa;
    CHECK_EQ(posix_spawn_file_actions_init(&fa), 0);
    CHECK_EQ(posix_spawn_file_actions_addopen(&fa, 1, out_path, O_WRONLY | O_CREAT | O_TRUNC, 0600),
             0);
    CHECK_EQ(posix_spawn_file_actions_addopen(&fa, 2, err_path, O_WRONLY | O_CREAT | O_TRUNC, 0600),
             0);
    pid_t pid = 0;
    int rc = posix_spawn(&pid, BO_BVHOPT_PATH, &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    CHECK_EQ(rc, 0);
    if (rc == 0) {
        int wstatus = 0;
        CHECK_EQ(waitpid(pid, &wstatus, 0), pid);
        r.status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
    }
    r.out = slurp(out_path);
    r.err = slurp(err_path);
    return r;
}

static inline void run_free(run_result *r) {
    free(r->out);
    free(r->err);
}

static inline int count_lines(const char *s) {
    int n = 0;
    for (; *s; ++s) {
        n += *s == '\n';
    }
    return n;
}

/* Runs args, expecting exit status `want`, nothing on stdout and exactly one stderr line
 * "bvhopt: ..." containing `needle`. */
static inline void expect_failure(const char *const *args, int want, const char *needle) {
    int before = bo_test_failures;
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, want);
    if (r.out && r.err) {
        CHECK_STR_EQ(r.out, "");
        CHECK_EQ(strncmp(r.err, "bvhopt: ", 8), 0);
        CHECK_EQ(count_lines(r.err), 1);
        CHECK_EQ(r.err[strlen(r.err) - 1], '\n');
        CHECK_CONTAINS(r.err, needle);
    }
    if (bo_test_failures != before) {
        fprintf(stderr, "  (bvhopt");
        for (size_t i = 0; args[i]; ++i) {
            fprintf(stderr, " '%s'", args[i]);
        }
        fprintf(stderr, " -> %d, stderr: %s)\n", r.status, r.err ? r.err : "");
    }
    run_free(&r);
}

/* Runs args, expecting exit status `want`, nothing on stdout and stderr exactly
 * `line` plus a newline (the whole diagnostic, pinned). */
static inline void expect_error_line(const char *const *args, int want, const char *line) {
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, want);
    if (r.out && r.err) {
        CHECK_STR_EQ(r.out, "");
        size_t n = strlen(r.err);
        CHECK(n > 0 && r.err[n - 1] == '\n');
        if (n > 0) {
            r.err[n - 1] = '\0';
        }
        CHECK_STR_EQ(r.err, line);
    }
    run_free(&r);
}

/* A JSON report file (--report), checked to parse. */
static inline json_t *load_report(const char *path) {
    json_error_t jerr;
    json_t *j = json_load_file(path, 0, &jerr);
    if (!j) {
        fprintf(stderr, "report %s: %s\n", path, jerr.text);
    }
    CHECK(j != NULL);
    return j;
}

/* Runs args, expecting exit 0, empty stderr and one JSON object on stdout. */
static inline json_t *run_json(const char *const *args) {
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    json_error_t jerr;
    /* json_loads rejects anything after the first value, so this checks "exactly one". */
    json_t *j = r.out ? json_loads(r.out, 0, &jerr) : NULL;
    if (!j) {
        fprintf(stderr, "%s:%d: stdout is not one JSON value (%s): %s\n", __FILE__, __LINE__,
                r.out ? jerr.text : "no output", r.out ? r.out : "");
        ++bo_test_failures;
    } else {
        CHECK(json_is_object(j));
    }
    run_free(&r);
    return j;
}

static inline long long get_int(const json_t *j, const char *key) {
    const json_t *v = json_object_get(j, key);
    if (!json_is_integer(v)) {
        fprintf(stderr, "%s:%d: key '%s' missing or not an integer\n", __FILE__, __LINE__, key);
        ++bo_test_failures;
        return -1;
    }
    return json_integer_value(v);
}

static inline double get_num(const json_t *j, const char *key) {
    const json_t *v = json_object_get(j, key);
    if (!json_is_number(v)) {
        fprintf(stderr, "%s:%d: key '%s' missing or not a number\n", __FILE__, __LINE__, key);
        ++bo_test_failures;
        return (double)NAN;
    }
    return json_number_value(v);
}

static inline const char *get_str(const json_t *j, const char *key) {
    const char *s = json_string_value(json_object_get(j, key));
    if (!s) {
        fprintf(stderr, "%s:%d: key '%s' missing or not a string\n", __FILE__, __LINE__, key);
        ++bo_test_failures;
    }
    return s;
}

static inline const char *write_tmp(const char *name, const char *text, char *path, size_t size) {
    snprintf(path, size, "%s/%s", tmp_dir, name);
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (f) {
        fputs(text, f);
        CHECK_EQ(fclose(f), 0);
    }
    return path;
}

/* Makes the mkdtemp folder the runs write into; false (and a message) on failure. */
static inline bool cli_run_setup(void) {
    const char *base = getenv("TMPDIR");
    snprintf(tmp_dir, sizeof tmp_dir, "%s/bo_cli_XXXXXX", base && *base ? base : "/tmp");
    if (!mkdtemp(tmp_dir)) {
        fprintf(stderr, "mkdtemp(%s): %s\n", tmp_dir, strerror(errno));
        return false;
    }
    snprintf(out_path, sizeof out_path, "%s/stdout", tmp_dir);
    snprintf(err_path, sizeof err_path, "%s/stderr", tmp_dir);
    return true;
}

/* Removes a flat folder a command wrote (main's --out) and everything in it. */
static inline void remove_flat_dir(const char *dir) {
    DIR *d = opendir(dir);
    if (d) {
        struct dirent *e;
        char path[1200];
        while ((e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) {
                snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
                remove(path);
            }
        }
        closedir(d);
    }
    CHECK_EQ(rmdir(dir), 0);
}

/* Removes the captured output and the folder (which must be empty by then). */
static inline void cli_run_teardown(void) {
    remove(out_path);
    remove(err_path);
    if (remove(tmp_dir) != 0) {
        fprintf(stderr, "cannot remove %s: %s (a test left a file behind)\n", tmp_dir,
                strerror(errno));
        ++bo_test_failures;
    }
}

#endif
