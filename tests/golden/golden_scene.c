/* One golden case: parse CASE/scene.pov and compare with the stored expectation.
 *
 *   golden_scene valid   CASE [--update-golden]   model as JSON == CASE/expected.json
 *   golden_scene invalid CASE [--update-golden]   first error == CASE/expected_error
 *                                                 ("line col" on line 1, then the message)
 * The parse runs with CASE as working directory, so names in messages are relative and
 * the goldens do not depend on where the tree lives. --update-golden rewrites the
 * expectation from the actual result; CI never passes it. */
#define _POSIX_C_SOURCE 200809L

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "scene_json.h"
#include "scenes/scene_parse.h"

static char *slurp(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    size_t got;
    while (buf && (got = fread(buf + n, 1, cap - n - 1, f)) > 0) {
        n += got;
        if (n + 1 == cap) {
            char *nb = realloc(buf, cap * 2);
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    fclose(f);
    if (buf) {
        buf[n] = '\0';
    }
    return buf;
}

static int write_text(const char *path, const char *text) {
    FILE *f = fopen(path, "wb");
    if (!f) {
        fprintf(stderr, "cannot write %s\n", path);
        return 1;
    }
    int bad = fputs(text, f) < 0;
    bad |= fclose(f) != 0;
    if (bad) {
        fprintf(stderr, "cannot write %s\n", path);
    }
    return bad;
}

static int run_valid(bool update) {
    scene *s = NULL;
    scene_warnings *w = NULL;
    bo_error err;
    bo_error_clear(&err);
    if (scene_warnings_create(&w, &err) != BO_OK) {
        return 1;
    }
    if (scene_parse_file("scene.pov", NULL, &s, w, &err) != BO_OK) {
        fprintf(stderr, "FAIL: %s:%u:%u: %s\n", err.file, err.line, err.column, err.message);
        scene_warnings_destroy(w);
        return 1;
    }
    json_t *got = scene_test_to_json(s, w);
    scene_destroy(s);
    scene_warnings_destroy(w);
    char *text = got ? json_dumps(got, JSON_INDENT(1) | JSON_REAL_PRECISION(17)) : NULL;
    if (!text) {
        json_decref(got);
        fprintf(stderr, "FAIL: cannot build the JSON dump\n");
        return 1;
    }
    int rc = 0;
    if (update) {
        size_t n = strlen(text);
        char *withnl = malloc(n + 2);
        memcpy(withnl, text, n);
        memcpy(withnl + n, "\n", 2);
        rc = write_text("expected.json", withnl);
        free(withnl);
        fprintf(stderr, "updated expected.json\n");
    } else {
        json_error_t jerr;
        json_t *want = json_load_file("expected.json", 0, &jerr);
        if (!want) {
            fprintf(stderr, "FAIL: expected.json: %s (line %d)\n", jerr.text, jerr.line);
            rc = 1;
        } else if (!json_equal(got, want)) {
            rc = 1;
            write_text("actual.json.tmp", text);
            fprintf(stderr, "FAIL: parsed model differs from expected.json; actual written to "
                            "actual.json.tmp (diff them)\n");
        }
        json_decref(want);
    }
    free(text);
    json_decref(got);
    return rc;
}

static int run_invalid(bool update) {
    scene *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    if (scene_parse_file("scene.pov", NULL, &s, NULL, &err) == BO_OK) {
        scene_destroy(s);
        fprintf(stderr, "FAIL: scene.pov parsed without error\n");
        return 1;
    }
    char got[BO_ERROR_MESSAGE_MAX + 64];
    snprintf(got, sizeof got, "%u %u\n%s\n", err.line, err.column, err.message);
    if (update) {
        fprintf(stderr, "updated expected_error\n");
        return write_text("expected_error", got);
    }
    char *want = slurp("expected_error");
    if (!want) {
        fprintf(stderr, "FAIL: no expected_error\n");
        return 1;
    }
    int rc = strcmp(want, got) != 0;
    if (rc) {
        fprintf(stderr, "FAIL:\n--- expected\n%s--- got\n%s", want, got);
    }
    if (err.line == 0 || err.column == 0) {
        fprintf(stderr, "FAIL: the error has no position\n");
        rc = 1;
    }
    free(want);
    return rc;
}

int main(int argc, char **argv) {
    if (argc < 3 || (strcmp(argv[1], "valid") != 0 && strcmp(argv[1], "invalid") != 0)) {
        fprintf(stderr, "usage: golden_scene valid|invalid CASE_DIR [--update-golden]\n");
        return 2;
    }
    bool update = argc > 3 && strcmp(argv[3], "--update-golden") == 0;
    if (chdir(argv[2]) != 0) {
        perror(argv[2]);
        return 1;
    }
    return strcmp(argv[1], "valid") == 0 ? run_valid(update) : run_invalid(update);
}
