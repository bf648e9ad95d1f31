/* Fuzz target: the scene lexer and parser on arbitrary bytes.
 *
 * Invariants checked on every input: a parse either succeeds with a scene that passes
 * scene_check (and flattens, or fails to flatten for a stated reason), or fails with no
 * scene and an error that carries a position when it is about the input. Includes other
 * than colors.inc fail (no folder), so runs touch no files. Limits are the defaults:
 * nesting 64, so deep inputs test the caps, not the stack. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/scene.h"
#include "scenes/scene_parse.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void fail(const char *what, const bo_error *err) {
    fprintf(stderr, "fuzz_scene_parse: %s (%s:%u:%u: %s)\n", what, err->file, err->line,
            err->column, err->message);
    abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    opt.max_warnings = 64;
    scene_warnings *w = NULL;
    bo_error err;
    bo_error_clear(&err);
    if (scene_warnings_create(&w, &err) != BO_OK) {
        return 0;
    }
    scene *s = NULL;
    bo_status st = scene_parse_string((const char *)data, size, "fuzz.pov", &opt, &s, w, &err);
    if (st == BO_OK) {
        bo_error chk;
        bo_error_clear(&chk);
        if (!s || err.status != BO_OK) {
            fail("success without a scene, or with an error set", &err);
        }
        if (scene_check(s, &chk) != BO_OK) {
            fail("parsed scene fails scene_check", &chk);
        }
        mesh *m = NULL;
        bo_status fst = scene_flatten(s, &m, NULL, &chk);
        if (fst != BO_OK && fst != BO_ERR_INVALID_ARG && fst != BO_ERR_LIMIT &&
            fst != BO_ERR_NOMEM) {
            fail("scene_flatten failed unexpectedly", &chk);
        }
        if (fst == BO_OK && mesh_n_triangles(m) != scene_count_triangles(s)) {
            fail("flattened triangle count differs", &chk);
        }
        mesh_destroy(m);
        for (size_t i = 0; i < scene_warnings_count(w); ++i) {
            const scene_warning *x = scene_warnings_get(w, i);
            if (x->line == 0 || x->column == 0) {
                fail("warning without a position", &err);
            }
        }
    } else {
        if (s) {
            fail("failure with a scene", &err);
        }
        if (err.status != st) {
            fail("returned status differs from the error's", &err);
        }
        if (st == BO_ERR_INTERNAL) {
            fail("internal error", &err);
        }
        if ((st == BO_ERR_PARSE || st == BO_ERR_LIMIT || st == BO_ERR_NOT_FOUND) &&
            (err.line == 0 || err.column == 0 || err.file[0] == '\0')) {
            fail("input error without a position", &err);
        }
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
    return 0;
}
