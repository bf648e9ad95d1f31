/* Comparing our render with a reference image (povray-reference.md section 9), in C,
 * without OIIO. Private to the jobs module. */
#ifndef JOBS_COMPARE_H
#define JOBS_COMPARE_H

#include <stdbool.h>
#include <stdint.h>

#define JOB_COMPARE_FAIL 0.004 /* a pixel "fails" above this error (about 1/255) */
#define JOB_COMPARE_WARN 0.001 /* and "warns" above this one */

typedef struct job__compare_result {
    uint32_t width, height;
    uint64_t nfail;               /* pixels whose error (largest RGB channel difference) > 0.004 */
    uint64_t nwarn;               /* pixels whose error > 0.001 */
    double mean_error;            /* mean |a - b| over pixels and the 3 channels */
    double rms_error;             /* sqrt of the mean squared difference, same set */
    double psnr;                  /* 20 log10(1 / rms); INFINITY when rms is 0 */
    double max_error;             /* largest channel difference */
    uint32_t max_x, max_y, max_c; /* where it is */
    uint64_t allowed_fail;        /* max(2, 0.0001 W H) */
    uint64_t allowed_warn;        /* 0.001 W H */
    bool pass;                    /* nfail <= allowed_fail, nwarn <= allowed_warn, mean <= 1e-4 */
} job__compare_result;

/* The IEEE half nearest to f (round to nearest, ties to even; overflow to infinity, NaN
 * kept), back as a float: what an EXR half channel stores. */
float job__round_to_half(float f);

/* Compares `ours` (width x height x ours_channels floats, rounded to half here first)
 * with `ref` (ref_channels per pixel, used as read), on channels 0-2 only, so an alpha
 * channel on either side is ignored. diff (NULL allowed, width x height x 3 floats)
 * receives |ours - ref| per channel. Both need >= 3 channels. */
void job__compare_images(const float *ours, uint32_t ours_channels, const float *ref,
                         uint32_t ref_channels, uint32_t width, uint32_t height,
                         float *diff /* out */, job__compare_result *out /* out */);

#endif
