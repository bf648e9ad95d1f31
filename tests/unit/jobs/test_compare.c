/* The image comparison of section 9 (jobs/images/compare.c) and its half rounding, on
 * synthetic images. White-box: includes the module's private header. */
#include "check.h"
#include "compare.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void test_half_values(void) {
    CHECK_DBL_EQ(job__round_to_half(1.0f), 1.0);
    CHECK_DBL_EQ(job__round_to_half(-2.5f), -2.5);
    /* Ties go to even: 1 + 2^-11 lies halfway between 1 and 1 + 2^-10. */
    CHECK_DBL_EQ(job__round_to_half(1.0f + 0x1p-11f), 1.0);
    CHECK_DBL_EQ(job__round_to_half(1.0f + 3 * 0x1p-11f), 1.0 + 0x1p-9);
    CHECK_DBL_EQ(job__round_to_half(1.0f + 0x1p-11f + 0x1p-20f), 1.0 + 0x1p-10);
    /* The value of povray-reference.md section 2. */
    CHECK_NEAR(job__round_to_half(0.52914f), 0.52930, 1e-5);
    CHECK_DBL_EQ(job__round_to_half(65504.0f), 65504.0);
    CHECK_DBL_EQ(job__round_to_half(65519.0f), 65504.0);
    CHECK(isinf(job__round_to_half(65520.0f)));
    CHECK(isnan(job__round_to_half(NAN)));
    /* Subnormal halves: multiples of 2^-24, ties to even. */
    CHECK_DBL_EQ(job__round_to_half(0x1p-24f), 0x1p-24);
    CHECK_DBL_EQ(job__round_to_half(0x1p-25f), 0.0);
    CHECK_DBL_EQ(job__round_to_half(3 * 0x1p-25f), 0x1p-23);
    CHECK_DBL_EQ(job__round_to_half(0x1p-14f - 0x1p-26f), 0x1p-14);
}

/* Against the compiler's own float -> _Float16 conversion where there is one. */
static void test_half_against_float16(void) {
#if defined(__FLT16_MAX__)
    for (uint64_t bits = 0; bits < 0x100000000ull; bits += 4099) {
        uint32_t b = (uint32_t)bits;
        float f;
        memcpy(&f, &b, sizeof f);
        if (isnan(f)) {
            continue;
        }
        float want = (float)(__extension__(_Float16) f);
        float got = job__round_to_half(f);
        if (memcmp(&want, &got, sizeof got) != 0) {
            CHECK_DBL_EQ(got, want);
            return;
        }
    }
#endif
}

static float *image(uint32_t w, uint32_t h, uint32_t ch, float v) {
    float *p = malloc(sizeof(float) * w * h * ch);
    for (size_t i = 0; i < (size_t)w * h * ch; ++i) {
        p[i] = v;
    }
    return p;
}

static void test_identical_and_alpha(void) {
    float *a = image(10, 10, 3, 0.25f);
    float *b = image(10, 10, 4, 0.25f);
    for (size_t i = 0; i < 100; ++i) {
        b[4 * i + 3] = 0.0f; /* alpha differs: ignored */
    }
    job__compare_result r;
    float diff[300];
    job__compare_images(a, 3, b, 4, 10, 10, diff, &r);
    CHECK_EQ(r.nfail, 0u);
    CHECK_EQ(r.nwarn, 0u);
    CHECK_DBL_EQ(r.mean_error, 0.0);
    CHECK(isinf(r.psnr));
    CHECK(r.pass);
    CHECK_DBL_EQ(diff[17], 0.0);
    free(a);
    free(b);
}

static void test_counts_and_verdict(void) {
    /* 100 x 100: allowed failures max(2, 1) = 2, allowed warnings 10. */
    float *a = image(100, 100, 3, 0.5f);
    float *b = image(100, 100, 3, 0.5f);
    a[3 * (7 * 100 + 5) + 2] = 0.51f; /* pixel (5, 7), blue: fails */
    job__compare_result r;
    job__compare_images(a, 3, b, 3, 100, 100, NULL, &r);
    CHECK_EQ(r.nfail, 1u);
    CHECK_EQ(r.nwarn, 1u);
    CHECK_EQ(r.allowed_fail, 2u);
    CHECK_EQ(r.allowed_warn, 10u);
    CHECK_EQ(r.max_x, 5u);
    CHECK_EQ(r.max_y, 7u);
    CHECK_EQ(r.max_c, 2u);
    CHECK_NEAR(r.max_error, 0.01, 3e-4);
    CHECK(r.pass);
    a[3 * 1] = 0.6f;
    a[3 * 2] = 0.6f;
    job__compare_images(a, 3, b, 3, 100, 100, NULL, &r);
    CHECK_EQ(r.nfail, 3u);
    CHECK(!r.pass); /* 3 > 2 */
    free(a);
    a = image(100, 100, 3, 0.5f);
    for (int i = 0; i < 11; ++i) {
        a[3 * (size_t)i] = 0.5025f; /* 0.002 after half rounding: warns, does not fail */
    }
    job__compare_images(a, 3, b, 3, 100, 100, NULL, &r);
    CHECK_EQ(r.nfail, 0u);
    CHECK_EQ(r.nwarn, 11u);
    CHECK(!r.pass); /* 11 > 10 */
    free(a);
    /* Mean: every value off by 0.0005 (one half step at 0.5): no warnings, mean 5e-4. */
    a = image(100, 100, 3, 0.5f + 0x1p-11f * 1.01f);
    job__compare_images(a, 3, b, 3, 100, 100, NULL, &r);
    CHECK_EQ(r.nwarn, 0u);
    CHECK_NEAR(r.mean_error, 0x1p-11, 1e-9);
    CHECK_NEAR(r.rms_error, 0x1p-11, 1e-9);
    CHECK(!r.pass);
    free(a);
    free(b);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_half_values), BO_TEST(test_half_against_float16),
        BO_TEST(test_identical_and_alpha), BO_TEST(test_counts_and_verdict)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
