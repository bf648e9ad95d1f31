/* The heat map of diff.png (jobs/images/compare_png.c): black below the warn threshold,
 * then colours along a log scale whose brightness rises with the error, the largest
 * channel difference counted. White-box: includes the module's private header. */
#include "check.h"
#include "compare_png.h"

#include <math.h>
#include <stdint.h>

/* The sRGB code img_write_png gives a linear value. */
static int srgb_code(float v) {
    double x = (double)v;
    double c = x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055;
    return (int)lround(255.0 * c);
}

/* The map of one pixel of difference (r, g, b), as sRGB codes. */
static void heat_of(float r, float g, float b, int code[3]) {
    float diff[3] = {r, g, b}, rgb[3] = {-1.0f, -1.0f, -1.0f};
    job__diff_heat(diff, 1, 1, rgb);
    for (int k = 0; k < 3; ++k) {
        code[k] = srgb_code(rgb[k]);
    }
}

static double brightness(const int c[3]) {
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
}

static void test_below_threshold_is_black(void) {
    int c[3];
    for (float e = 0.0f; e < 0.00099f; e += 0.0001f) {
        heat_of(e, e / 2, 0.0f, c);
        CHECK_EQ(c[0] + c[1] + c[2], 0);
    }
}

static void test_ends_of_the_scale(void) {
    int c[3];
    heat_of((float)JOB_DIFF_HEAT_MIN, 0.0f, 0.0f, c); /* the first colour: dark purple */
    CHECK_EQ(c[0], 40);
    CHECK_EQ(c[1], 11);
    CHECK_EQ(c[2], 84);
    heat_of(0.0f, 1.0f, 0.0f, c); /* the last: pale yellow */
    CHECK_EQ(c[0], 252);
    CHECK_EQ(c[1], 255);
    CHECK_EQ(c[2], 164);
    int over[3], nan_c[3];
    heat_of(0.0f, 0.0f, 7.5f, over); /* beyond 1: clamped */
    heat_of(NAN, 0.0f, 0.0f, nan_c); /* NaN: the largest error */
    for (int k = 0; k < 3; ++k) {
        CHECK_EQ(over[k], c[k]);
        CHECK_EQ(nan_c[k], c[k]);
    }
}

static void test_largest_channel_counts(void) {
    int a[3], b[3];
    heat_of(0.02f, 0.001f, 0.0f, a);
    heat_of(0.0f, 0.0f, 0.02f, b);
    for (int k = 0; k < 3; ++k) {
        CHECK_EQ(a[k], b[k]);
    }
}

/* Brighter with every step up the scale, from 0.001 to 1 (48 steps of 1/16 decade). */
static void test_brightness_rises(void) {
    int prev[3];
    heat_of((float)JOB_DIFF_HEAT_MIN, 0.0f, 0.0f, prev);
    for (int i = 1; i <= 48; ++i) {
        float e = (float)(JOB_DIFF_HEAT_MIN * pow(10.0, i / 16.0));
        int c[3];
        heat_of(e, 0.0f, 0.0f, c);
        CHECK_DBL_GT(brightness(c), brightness(prev));
        for (int k = 0; k < 3; ++k) {
            prev[k] = c[k];
        }
    }
}

static void test_whole_image(void) {
    /* 3 x 2 pixels: each lands in its own place of the output. */
    float diff[18] = {0}, rgb[18];
    diff[3 * 4 + 1] = 1.0f;
    job__diff_heat(diff, 3, 2, rgb);
    for (int p = 0; p < 6; ++p) {
        int sum = srgb_code(rgb[3 * p]) + srgb_code(rgb[3 * p + 1]) + srgb_code(rgb[3 * p + 2]);
        CHECK_EQ(sum, p == 4 ? 252 + 255 + 164 : 0);
    }
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_below_threshold_is_black),
                                         BO_TEST(test_ends_of_the_scale),
                                         BO_TEST(test_largest_channel_counts),
                                         BO_TEST(test_brightness_rises), BO_TEST(test_whole_image)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
