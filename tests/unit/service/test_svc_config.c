/* Command-line parsing of bvhoptd: --listen forms, ranges, unknown options, loopback. */
#include "check.h"
#include "service/svc_config.h"

#include <string.h>

static void test_listen(void) {
    char host[SVC_HOST_SIZE];
    uint16_t port = 1;
    CHECK_OK(svc_config_parse_listen("127.0.0.1:0", host, &port, NULL), NULL);
    CHECK_STR_EQ(host, "127.0.0.1");
    CHECK_EQ(port, 0);
    CHECK_OK(svc_config_parse_listen("[::1]:8080", host, &port, NULL), NULL);
    CHECK_STR_EQ(host, "::1");
    CHECK_EQ(port, 8080);
    CHECK_OK(svc_config_parse_listen(":9000", host, &port, NULL), NULL);
    CHECK_STR_EQ(host, "127.0.0.1");
    CHECK_EQ(svc_config_parse_listen("127.0.0.1", host, &port, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(svc_config_parse_listen("127.0.0.1:65536", host, &port, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(svc_config_parse_listen("127.0.0.1:x", host, &port, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(svc_config_parse_listen("::1:80", host, &port, NULL), BO_ERR_INVALID_ARG);
}

static void test_args(void) {
    svc_config c;
    svc_config_defaults(&c);
    CHECK_EQ(c.port, 8080);
    CHECK_EQ(c.workers, 1);
    char *argv[] = {"bvhoptd",     "--listen", "0.0.0.0:0",  "--workers=3", "--data",   "/tmp/d",
                    "--max-queue", "5",        "--max-body", "1000",        "--tokens", "/tmp/t"};
    bool help = true;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(svc_config_parse_args(&c, 12, argv, &help, &err), &err);
    CHECK(!help);
    CHECK_STR_EQ(c.host, "0.0.0.0");
    CHECK_EQ(c.workers, 3);
    CHECK_STR_EQ(c.data_dir, "/tmp/d");
    CHECK_EQ(c.max_queue, 5);
    CHECK_EQ(c.max_body, 1000);
    CHECK_STR_EQ(c.tokens_path, "/tmp/t");
}

static void test_bad_args(void) {
    svc_config c;
    svc_config_defaults(&c);
    bo_error err;
    char *unknown[] = {"bvhoptd", "--frobnicate", "1"};
    bo_error_clear(&err);
    CHECK_EQ(svc_config_parse_args(&c, 3, unknown, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "--frobnicate");
    char *too_many_workers[] = {"bvhoptd", "--workers", "65"};
    bo_error_clear(&err);
    CHECK_EQ(svc_config_parse_args(&c, 3, too_many_workers, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "--workers");
    char *missing[] = {"bvhoptd", "--data"};
    bo_error_clear(&err);
    CHECK_EQ(svc_config_parse_args(&c, 2, missing, NULL, &err), BO_ERR_INVALID_ARG);
    char *help[] = {"bvhoptd", "--help"};
    bool h = false;
    CHECK_OK(svc_config_parse_args(&c, 2, help, &h, NULL), NULL);
    CHECK(h);
}

static void test_loopback(void) {
    CHECK(svc_config_host_is_loopback("127.0.0.1"));
    CHECK(svc_config_host_is_loopback("127.1.2.3"));
    CHECK(svc_config_host_is_loopback("::1"));
    CHECK(svc_config_host_is_loopback("localhost"));
    CHECK(!svc_config_host_is_loopback("0.0.0.0"));
    CHECK(!svc_config_host_is_loopback("10.0.0.1"));
    CHECK(!svc_config_host_is_loopback("::"));
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_listen), BO_TEST(test_args),
                                         BO_TEST(test_bad_args), BO_TEST(test_loopback)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
