/* Minimal test harness: CHECK_* macros that print file:line and both values, a test
 * runner, and skip support (exit code 77, which CTest reports as skipped). */
#ifndef BO_TEST_CHECK_H
#define BO_TEST_CHECK_H

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/status.h"

#define BO_TEST_SKIP 77

static int bo_test_failures;

#define CHECK(cond)                                                                             \
    do {                                                                                        \
        if (!(cond)) {                                                                          \
            fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond);            \
            ++bo_test_failures;                                                                 \
        }                                                                                       \
    } while (0)

#define CHECK_INT_OP(a, op, b)                                                                  \
    do {                                                                                        \
        long long va_ = (long long)(a), vb_ = (long long)(b);                                   \
        if (!(va_ op vb_)) {                                                                    \
            fprintf(stderr, "%s:%d: CHECK(%s %s %s) failed: %lld vs %lld\n", __FILE__,          \
                    __LINE__, #a, #op, #b, va_, vb_);                                           \
            ++bo_test_failures;                                                                 \
        }                                                                                       \
    } while (0)

#define CHECK_EQ(a, b) CHECK_INT_OP(a, ==, b)
#define CHECK_NE(a, b) CHECK_INT_OP(a, !=, b)
#define CHECK_LT(a, b) CHECK_INT_OP(a, <, b)
#define CHECK_LE(a, b) CHECK_INT_OP(a, <=, b)
#define CHECK_GT(a, b) CHECK_INT_OP(a, >, b)
#define CHECK_GE(a, b) CHECK_INT_OP(a, >=, b)

#define CHECK_DBL_OP(a, op, b)                                                                  \
    do {                                                                                        \
        double va_ = (double)(a), vb_ = (double)(b);                                            \
        if (!(va_ op vb_)) {                                                                    \
            fprintf(stderr, "%s:%d: CHECK(%s %s %s) failed: %.17g vs %.17g\n", __FILE__,        \
                    __LINE__, #a, #op, #b, va_, vb_);                                           \
            ++bo_test_failures;                                                                 \
        }                                                                                       \
    } while (0)

#define CHECK_DBL_EQ(a, b) CHECK_DBL_OP(a, ==, b)
#define CHECK_DBL_LE(a, b) CHECK_DBL_OP(a, <=, b)
#define CHECK_DBL_LT(a, b) CHECK_DBL_OP(a, <, b)
#define CHECK_DBL_GE(a, b) CHECK_DBL_OP(a, >=, b)
#define CHECK_DBL_GT(a, b) CHECK_DBL_OP(a, >, b)

/* |a - b| <= tol * max(1, |a|, |b|) */
#define CHECK_NEAR(a, b, tol)                                                                   \
    do {                                                                                        \
        double va_ = (double)(a), vb_ = (double)(b);                                            \
        double sc_ = fmax(1.0, fmax(fabs(va_), fabs(vb_)));                                     \
        if (!(fabs(va_ - vb_) <= (tol) * sc_)) {                                                \
            fprintf(stderr, "%s:%d: CHECK_NEAR(%s, %s) failed: %.17g vs %.17g\n", __FILE__,     \
                    __LINE__, #a, #b, va_, vb_);                                                \
            ++bo_test_failures;                                                                 \
        }                                                                                       \
    } while (0)

#define CHECK_STR_EQ(a, b)                                                                      \
    do {                                                                                        \
        const char *va_ = (a), *vb_ = (b);                                                      \
        if (!va_ || !vb_ || strcmp(va_, vb_) != 0) {                                            \
            fprintf(stderr, "%s:%d: CHECK_STR_EQ(%s, %s) failed: \"%s\" vs \"%s\"\n",           \
                    __FILE__, __LINE__, #a, #b, va_ ? va_ : "(null)", vb_ ? vb_ : "(null)");    \
            ++bo_test_failures;                                                                 \
        }                                                                                       \
    } while (0)

/* Substring check, for error messages. */
#define CHECK_CONTAINS(hay, needle)                                                             \
    do {                                                                                        \
        const char *vh_ = (hay), *vn_ = (needle);                                               \
        if (!vh_ || !strstr(vh_, vn_)) {                                                        \
            fprintf(stderr, "%s:%d: \"%s\" does not contain \"%s\"\n", __FILE__, __LINE__,      \
                    vh_ ? vh_ : "(null)", vn_);                                                 \
            ++bo_test_failures;                                                                 \
        }                                                                                       \
    } while (0)

/* Checks a bo_status against BO_OK and prints the error message when it is not. */
#define CHECK_OK(expr, errp)                                                                    \
    do {                                                                                        \
        int st_ = (int)(expr);                                                                  \
        const bo_error *e_ = (errp);                                                            \
        if (st_ != 0) {                                                                         \
            fprintf(stderr, "%s:%d: %s returned %d: %s\n", __FILE__, __LINE__, #expr, st_,      \
                    e_ ? e_->message : "");                                                     \
            ++bo_test_failures;                                                                 \
        }                                                                                       \
    } while (0)

typedef void (*bo_test_fn)(void);
typedef struct {
    const char *name;
    bo_test_fn fn;
} bo_test_case;

#define BO_TEST(fn) {#fn, fn}

/* Runs every case (or only the one named by argv[1]) and returns the exit code. */
static inline int bo_test_run(int argc, char **argv, const bo_test_case *cases, size_t n) {
    int ran = 0;
    for (size_t i = 0; i < n; ++i) {
        if (argc > 1 && strcmp(argv[1], cases[i].name) != 0) {
            continue;
        }
        int before = bo_test_failures;
        cases[i].fn();
        ++ran;
        fprintf(stderr, "%s %s\n", bo_test_failures == before ? "ok  " : "FAIL", cases[i].name);
    }
    if (ran == 0) {
        fprintf(stderr, "no test case matched\n");
        return 1;
    }
    return bo_test_failures ? 1 : 0;
}

/* Small deterministic PRNG for tests (splitmix64). */
static inline uint64_t bo_test_rand_u64(uint64_t *state) {
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static inline double bo_test_rand01(uint64_t *state) {
    return (double)(bo_test_rand_u64(state) >> 11) * (1.0 / 9007199254740992.0);
}

/* The team's shared data folder: $BVHOPT_SHARED, else the path CMake was given.
 * Returns NULL (and prints why) when it is absent, so the caller can skip. */
static inline const char *bo_test_shared_dir(void) {
    const char *env = getenv("BVHOPT_SHARED");
    const char *dir = (env && *env) ? env : BO_SHARED_DIR;
    char probe[4096];
    snprintf(probe, sizeof probe, "%s/scenes/MANIFEST.md", dir);
    FILE *f = fopen(probe, "rb");
    if (!f) {
        fprintf(stderr, "SKIP: shared data folder not found at %s (set BVHOPT_SHARED)\n", dir);
        return NULL;
    }
    fclose(f);
    return dir;
}

#endif
