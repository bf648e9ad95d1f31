/* For the tests that need POV-Ray (label needs_povray): find it on PATH, and when it is
 * not there, skip (exit 77, which their SKIP_RETURN_CODE 77 makes CTest report as
 * skipped) with the reason printed, except under CI (CI=true or CI=1), which installs
 * povray: there its absence fails the test, so that a broken CI image cannot pass
 * silently. */
#ifndef BO_TEST_NEED_POVRAY_H
#define BO_TEST_NEED_POVRAY_H

#include "check.h"

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* The povray program on PATH into buf (buf may be NULL); false when there is none. */
static inline bool bo_test_find_povray(char *buf, size_t size) {
    const char *path = getenv("PATH");
    char tmp[4096];
    if (buf == NULL) {
        buf = tmp;
        size = sizeof tmp;
    }
    while (path != NULL && *path != '\0') {
        const char *end = strchr(path, ':');
        size_t n = end != NULL ? (size_t)(end - path) : strlen(path);
        int k = snprintf(buf, size, "%.*s/povray", (int)n, n > 0 ? path : ".");
        if (k > 0 && (size_t)k < size && access(buf, X_OK) == 0) {
            return true;
        }
        path += n + (end != NULL ? 1 : 0);
    }
    return false;
}

static inline bool bo_test_under_ci(void) {
    const char *ci = getenv("CI");
    return ci != NULL && (strcmp(ci, "true") == 0 || strcmp(ci, "1") == 0);
}

/* The exit code of a test that needs povray and found none (what: the part that needed
 * it): 1 under CI, else 77. Prints why. */
static inline int bo_test_without_povray(const char *what) {
    if (bo_test_under_ci()) {
        fprintf(stderr,
                "FAIL: %s needs povray, which is not on PATH, and CI=%s (CI installs "
                "povray: see .ci/packages.txt)\n",
                what, getenv("CI"));
        return 1;
    }
    printf("SKIP: %s needs povray, which is not on PATH\n", what);
    return BO_TEST_SKIP;
}

#endif
