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

/* The trust options: header deadline, retention, durability. */
static void test_trust_options(void) {
    svc_config c;
    svc_config_defaults(&c);
    CHECK_EQ(c.header_timeout_seconds, 10);
    CHECK_EQ(c.retain_days, 0);
    CHECK_EQ(c.max_disk, 0);
    CHECK_EQ(c.sweep_interval_seconds, 60);
    CHECK(!c.sync_normal);
    char *argv[] = {"bvhoptd",          "--header-timeout", "3",         "--retain-days", "7",
                    "--max-disk",       "3G",               "--sync",    "normal",
                    "--sweep-interval", "5"};
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(svc_config_parse_args(&c, 11, argv, NULL, &err), &err);
    CHECK_EQ(c.header_timeout_seconds, 3);
    CHECK_EQ(c.retain_days, 7);
    CHECK_EQ(c.max_disk, UINT64_C(3) << 30);
    CHECK(c.sync_normal);
    CHECK_EQ(c.sweep_interval_seconds, 5);
    struct {
        const char *text;
        uint64_t bytes; /* 0: refused */
    } sizes[] = {
        {"0", 0},          {"1", 1},         {"512", 512},     {"10K", 10240},
        {"10KiB", 10240},  {"10kB", 10240},  {"2M", 2097152},  {"3G", 3221225472ull},
        {"1T", 1099511627776ull},            {"", 0},          {"G", 0},
        {"-1", 0},         {"1X", 0},        {"1.5.2G", 0},    {"99999999999T", 0},
        {"nan", 0},        {"1e3", 0},       {"1.5G", 0},      {"10kb", 0},
    };
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; ++i) {
        uint64_t v = 12345;
        bo_error_clear(&err);
        bo_status st = svc_config_parse_size("--max-disk", sizes[i].text, &v, &err);
        if (sizes[i].bytes == 0 && strcmp(sizes[i].text, "0") != 0) {
            CHECK_EQ(st, BO_ERR_INVALID_ARG);
            CHECK_CONTAINS(err.message, "--max-disk");
        } else {
            CHECK_OK(st, &err);
            CHECK_EQ(v, sizes[i].bytes);
        }
    }
    char *bad_sync[] = {"bvhoptd", "--sync", "off"};
    bo_error_clear(&err);
    CHECK_EQ(svc_config_parse_args(&c, 3, bad_sync, NULL, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "--sync");
    char *zero_deadline[] = {"bvhoptd", "--header-timeout", "0"};
    CHECK_EQ(svc_config_parse_args(&c, 3, zero_deadline, NULL, NULL), BO_ERR_INVALID_ARG);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_listen), BO_TEST(test_args),
                                         BO_TEST(test_bad_args), BO_TEST(test_loopback),
                                         BO_TEST(test_trust_options)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
