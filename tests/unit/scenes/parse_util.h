/* Helpers for parser tests: parse a string, or expect an error at a position. */
#ifndef BO_TEST_PARSE_UTIL_H
#define BO_TEST_PARSE_UTIL_H

#include <string.h>

#include "check.h"
#include "scenes/scene_parse.h"

/* Parses src (with opt, NULL = defaults); NULL and a printed message on failure. */
static inline scene *parse_ok(const char *src, const scene_parse_options *opt,
                              scene_warnings *w) {
    scene *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    if (scene_parse_string(src, strlen(src), "t.pov", opt, &s, w, &err) != BO_OK) {
        fprintf(stderr, "unexpected error: %s:%u:%u: %s\n", err.file, err.line, err.column,
                err.message);
        ++bo_test_failures;
        return NULL;
    }
    return s;
}

#define CHECK_PARSE_ERROR(src, status, want_line, want_col, msg)                                         \
    do {                                                                                        \
        scene *s_ = NULL;                                                                       \
        bo_error e_;                                                                            \
        bo_error_clear(&e_);                                                                    \
        CHECK_EQ(scene_parse_string((src), strlen(src), "t.pov", NULL, &s_, NULL, &e_),         \
                 (status));                                                                     \
        CHECK(s_ == NULL);                                                                      \
        CHECK_EQ(e_.line, (want_line));                                                              \
        CHECK_EQ(e_.column, (want_col));                                                             \
        CHECK_CONTAINS(e_.message, (msg));                                                      \
    } while (0)

#endif
