/* SHA-256 (jobs/sha256.h): the FIPS 180-2 / NIST example vectors, the padding
 * boundaries (55, 56, 63, 64, 65 and 119 bytes, values from sha256sum), and incremental
 * updates split at every offset agreeing with the one-shot hash. */
#include "check.h"
#include "jobs/sha256.h"

#include <stdint.h>
#include <string.h>

static void check_vector(const char *msg, const char *expected) {
    char hex[65];
    job_sha256_hex(msg, strlen(msg), hex);
    CHECK_STR_EQ(hex, expected);
}

static void test_nist_vectors(void) {
    check_vector("", "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    check_vector("abc", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    check_vector("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq",
                 "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    check_vector("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopq"
                 "klmnopqrlmnopqrsmnopqrstnopqrstu",
                 "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
}

static void test_empty_update_with_null(void) {
    job_sha256 s;
    char hex[65];
    job_sha256_init(&s);
    job_sha256_update(&s, NULL, 0);
    job_sha256_update(&s, "ab", 2);
    job_sha256_update(&s, NULL, 0);
    job_sha256_update(&s, "c", 1);
    job_sha256_final_hex(&s, hex);
    CHECK_STR_EQ(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

/* One million 'a', fed in uneven pieces (1000 x 1000 would stay block-aligned). */
static void test_million_a(void) {
    static char a[1000];
    memset(a, 'a', sizeof a);
    job_sha256 s;
    job_sha256_init(&s);
    size_t left = 1000000, piece = 1;
    while (left > 0) {
        size_t n = piece < left ? piece : left;
        job_sha256_update(&s, a, n);
        left -= n;
        piece = piece % 977 + 13; /* 13..989: within a */
    }
    char hex[65];
    job_sha256_final_hex(&s, hex);
    CHECK_STR_EQ(hex, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
    CHECK_EQ(strlen(hex), 64);
}

static void test_padding_boundaries(void) {
    static const struct {
        size_t n;
        const char *hex;
    } cases[] = {
        {55, "d5e285683cd4efc02d021a5c62014694958901005d6f71e89e0989fac77e4072"},
        {56, "04c26261370ee7541549d16dee320c723e3fd14671e66a099afe0a377c16888e"},
        {63, "75220b47218278e656f2013bb8f0c455a25eaf01e86c64924e9d48d89776d6f2"},
        {64, "7ce100971f64e7001e8fe5a51973ecdfe1ced42befe7ee8d5fd6219506b5393c"},
        {65, "9537c5fdf120482f7d58d25e9ed583f52c02b4e304ea814db1633ad565aed7e9"},
        {119, "000b48d4edf0fa7bee3c6236ecd2785baa5db4eeb8bb54341b029e0d9fa5fb0c"},
    };
    char x[128];
    memset(x, 'x', sizeof x);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        char hex[65];
        job_sha256_hex(x, cases[i].n, hex);
        CHECK_STR_EQ(hex, cases[i].hex);
    }
}

/* A 200-byte message split into two (and three) updates at every offset 0..130. */
static void test_incremental_splits(void) {
    uint8_t msg[200];
    for (int i = 0; i < 200; ++i) {
        msg[i] = (uint8_t)((i * 7 + 3) & 0xff);
    }
    char one_shot[65];
    job_sha256_hex(msg, sizeof msg, one_shot);
    /* python3 -c "...bytes((i*7+3)&0xff for i in range(200))" | sha256sum */
    CHECK_STR_EQ(one_shot, "2c7e18c942ef065b526a2d4e5546283749cd3ddfb51d8fc71f42717363685f46");
    for (size_t cut = 0; cut <= 130; ++cut) {
        job_sha256 s;
        char hex[65];
        job_sha256_init(&s);
        job_sha256_update(&s, msg, cut);
        job_sha256_update(&s, msg + cut, sizeof msg - cut);
        job_sha256_final_hex(&s, hex);
        if (strcmp(hex, one_shot) != 0) {
            fprintf(stderr, "split at %zu\n", cut);
        }
        CHECK_STR_EQ(hex, one_shot);

        size_t cut2 = cut + (sizeof msg - cut) / 3;
        job_sha256_init(&s);
        job_sha256_update(&s, msg, cut);
        job_sha256_update(&s, msg + cut, cut2 - cut);
        job_sha256_update(&s, msg + cut2, sizeof msg - cut2);
        job_sha256_final_hex(&s, hex);
        CHECK_STR_EQ(hex, one_shot);
    }
    /* Byte by byte. */
    job_sha256 s;
    char hex[65];
    job_sha256_init(&s);
    for (size_t i = 0; i < sizeof msg; ++i) {
        job_sha256_update(&s, msg + i, 1);
    }
    job_sha256_final_hex(&s, hex);
    CHECK_STR_EQ(hex, one_shot);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_nist_vectors),       BO_TEST(test_empty_update_with_null),
        BO_TEST(test_million_a),          BO_TEST(test_padding_boundaries),
        BO_TEST(test_incremental_splits),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
