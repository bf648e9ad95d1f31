/* The job resource cache: a hit only for the same id and version, a newer version
 * replaces an older one, an older one never replaces a newer one, slot collisions. */
#include "check.h"
#include "svc_job_cache.h"

#include <stdlib.h>
#include <string.h>

static bool get_is(svc_job_cache *c, const char *id, int64_t v, const char *want) {
    char *body = NULL;
    size_t n = 0;
    bool hit = svc_job_cache_get(c, id, v, &body, &n);
    bool ok = want == NULL ? !hit && body == NULL
                           : hit && n == strlen(want) && memcmp(body, want, n) == 0;
    free(body);
    return ok;
}

static void test_versions(void) {
    svc_job_cache *c = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(svc_job_cache_create(64, &c, &err), &err);
    const char *a = "0123456789abcdef";
    CHECK(get_is(c, a, 1, NULL));
    svc_job_cache_put(c, a, 1, "v1\n", 3);
    CHECK(get_is(c, a, 1, "v1\n"));
    CHECK(get_is(c, a, 2, NULL)); /* another version is a miss */
    CHECK(get_is(c, "0123456789abcdee", 1, NULL));
    svc_job_cache_put(c, a, 3, "v3\n", 3);
    CHECK(get_is(c, a, 3, "v3\n"));
    CHECK(get_is(c, a, 1, NULL));
    svc_job_cache_put(c, a, 2, "v2\n", 3); /* a late renderer of an older version */
    CHECK(get_is(c, a, 3, "v3\n"));
    CHECK(get_is(c, a, 2, NULL));
    svc_job_cache_put(c, "short", 1, "x", 1); /* not a job id: ignored */
    CHECK(get_is(c, "short", 1, NULL));
    svc_job_cache_destroy(c);
    svc_job_cache_destroy(NULL);
    CHECK_EQ(svc_job_cache_create(0, &c, NULL), BO_ERR_INVALID_ARG);
    CHECK(c == NULL);
}

/* One slot: every job shares it, the last put wins, and no other id ever hits. */
static void test_collisions(void) {
    svc_job_cache *c = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(svc_job_cache_create(1, &c, &err), &err);
    svc_job_cache_put(c, "aaaaaaaaaaaaaaaa", 5, "a5", 2);
    svc_job_cache_put(c, "bbbbbbbbbbbbbbbb", 1, "b1", 2);
    CHECK(get_is(c, "bbbbbbbbbbbbbbbb", 1, "b1"));
    CHECK(get_is(c, "aaaaaaaaaaaaaaaa", 5, NULL));
    CHECK(get_is(c, "aaaaaaaaaaaaaaaa", 1, NULL));
    svc_job_cache_put(c, "aaaaaaaaaaaaaaaa", 2, "a2", 2); /* another job: replaces */
    CHECK(get_is(c, "aaaaaaaaaaaaaaaa", 2, "a2"));
    svc_job_cache_destroy(c);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_versions), BO_TEST(test_collisions)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
