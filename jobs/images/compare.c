/* The section 9 metric, and float -> half -> float rounding. */
#include "compare.h"

#include <math.h>
#include <string.h>

float job__round_to_half(float f) {
    uint32_t x;
    memcpy(&x, &f, sizeof x);
    uint32_t sign = x & 0x80000000u;
    uint32_t ax = x & 0x7fffffffu;
    if (ax >= 0x7f800000u) {
        return f; /* infinity or NaN */
    }
    float a;
    memcpy(&a, &ax, sizeof a);
    float r;
    if (a >= 65520.0f) { /* rounds past the largest half, 65504 */
        r = INFINITY;
    } else if (a < 6.103515625e-05f) {
        /* Subnormal half: a multiple of 2^-24. rintf rounds to nearest even, and the
         * product and quotient by a power of two are exact. */
        r = rintf(a * 16777216.0f) / 16777216.0f;
    } else {
        /* Normal: keep 10 of the 23 mantissa bits, ties to even. */
        uint32_t lsb = (ax >> 13) & 1u;
        uint32_t y = (ax + 0x0fffu + lsb) & ~0x1fffu;
        memcpy(&r, &y, sizeof r);
    }
    uint32_t ry;
    memcpy(&ry, &r, sizeof ry);
    ry |= sign;
    memcpy(&r, &ry, sizeof r);
    return r;
}

void job__compare_images(const float *ours, uint32_t ours_channels, const float *ref,
                         uint32_t ref_channels, uint32_t width, uint32_t height, float *diff,
                         job__compare_result *out) {
    memset(out, 0, sizeof *out);
    out->width = width;
    out->height = height;
    double sum = 0.0, sum2 = 0.0;
    uint64_t n_px = (uint64_t)width * height;
    for (uint32_t y = 0; y < height; ++y) {
        for (uint32_t x = 0; x < width; ++x) {
            size_t p = (size_t)y * width + x;
            double e_px = 0.0;
            for (uint32_t c = 0; c < 3; ++c) {
                float a = job__round_to_half(ours[p * ours_channels + c]);
                float b = ref[p * ref_channels + c];
                double e = fabs((double)a - (double)b);
                if (isnan(e)) {
                    e = (double)INFINITY;
                }
                if (diff != NULL) {
                    diff[p * 3 + c] = (float)e;
                }
                sum += e;
                sum2 += e * e;
                if (e > out->max_error) {
                    out->max_error = e;
                    out->max_x = x;
                    out->max_y = y;
                    out->max_c = c;
                }
                if (e > e_px) {
                    e_px = e;
                }
            }
            out->nfail += e_px > JOB_COMPARE_FAIL;
            out->nwarn += e_px > JOB_COMPARE_WARN;
        }
    }
    double n = (double)n_px * 3.0;
    out->mean_error = n > 0 ? sum / n : 0.0;
    out->rms_error = n > 0 ? sqrt(sum2 / n) : 0.0;
    out->psnr = out->rms_error > 0 ? 20.0 * log10(1.0 / out->rms_error) : (double)INFINITY;
    uint64_t af = (uint64_t)(0.0001 * (double)n_px);
    out->allowed_fail = af > 2 ? af : 2;
    out->allowed_warn = (uint64_t)(0.001 * (double)n_px);
    out->pass = out->nfail <= out->allowed_fail && out->nwarn <= out->allowed_warn &&
                out->mean_error <= 1e-4;
}
