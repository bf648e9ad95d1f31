/* Bearer tokens: file parsing, the header form, constant-time equality. */
#include "check.h"
#include "svc_auth.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void test_ct_equal(void) {
    CHECK(svc_ct_equal("secret", 6, "secret", 6));
    CHECK(!svc_ct_equal("secreT", 6, "secret", 6));
    CHECK(!svc_ct_equal("secre", 5, "secret", 6));
    CHECK(!svc_ct_equal("secrets", 7, "secret", 6));
    CHECK(!svc_ct_equal("", 0, "secret", 6));
    CHECK(svc_ct_equal("", 0, "", 0));
}

static void test_check_header(void) {
    const char *list[] = {"alpha", "beta-123"};
    svc_tokens *t = NULL;
    CHECK_OK(svc_tokens_from_list(list, 2, &t, NULL), NULL);
    CHECK(svc_tokens_check(t, "Bearer alpha"));
    CHECK(svc_tokens_check(t, "bearer beta-123"));
    CHECK(svc_tokens_check(t, "Bearer  alpha "));
    CHECK(!svc_tokens_check(t, "Bearer alph"));
    CHECK(!svc_tokens_check(t, "Bearer alphaa"));
    CHECK(!svc_tokens_check(t, "Basic alpha"));
    CHECK(!svc_tokens_check(t, "alpha"));
    CHECK(!svc_tokens_check(t, "Bearer "));
    CHECK(!svc_tokens_check(t, NULL));
    svc_tokens_destroy(t);
}

/* The same length limit holds for a list as for a file: a token the dashboard's cookie
 * could not carry is refused when the set is made, not ignored later. */
static void test_list_token_length(void) {
    static char longest[SVC_TOKEN_MAX_LEN + 1], too_long[SVC_TOKEN_MAX_LEN + 2];
    memset(longest, 'a', SVC_TOKEN_MAX_LEN);
    memset(too_long, 'b', SVC_TOKEN_MAX_LEN + 1);
    const char *ok_list[] = {longest}, *bad_list[] = {"short", too_long};
    svc_tokens *t = NULL;
    CHECK_OK(svc_tokens_from_list(ok_list, 1, &t, NULL), NULL);
    svc_tokens_destroy(t);
    t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(svc_tokens_from_list(bad_list, 2, &t, &err), BO_ERR_LIMIT);
    CHECK(t == NULL);
    CHECK_CONTAINS(err.message, "longer than 512");
}

static void test_load_file(void) {
    char path[] = "/tmp/bvhoptd-tokens-XXXXXX";
    int fd = mkstemp(path);
    CHECK(fd >= 0);
    FILE *f = fdopen(fd, "w");
    CHECK(f != NULL);
    fputs("# comment\n\n  tok-one  \r\ntok-two\n", f);
    CHECK_EQ(fclose(f), 0);
    svc_tokens *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(svc_tokens_load(path, &t, &err), &err);
    CHECK(svc_tokens_check(t, "Bearer tok-one"));
    CHECK(svc_tokens_check(t, "Bearer tok-two"));
    CHECK(!svc_tokens_check(t, "Bearer # comment"));
    svc_tokens_destroy(t);

    /* A file without tokens is refused, not read as "no auth". */
    f = fopen(path, "w");
    CHECK(f != NULL);
    fputs("# only a comment\n\n", f);
    CHECK_EQ(fclose(f), 0);
    bo_error_clear(&err);
    CHECK_EQ(svc_tokens_load(path, &t, &err), BO_ERR_INVALID_ARG);
    CHECK(t == NULL);
    CHECK_EQ(unlink(path), 0);
    bo_error_clear(&err);
    CHECK_EQ(svc_tokens_load(path, &t, &err), BO_ERR_IO);
    CHECK_CONTAINS(err.message, path);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_ct_equal), BO_TEST(test_check_header),
                                         BO_TEST(test_load_file), BO_TEST(test_list_token_length)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
