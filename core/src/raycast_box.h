/* The slab tests of one ray against the child boxes of a 4- or 8-wide node, for the
 * instruction set the including file is built for: 256-bit rows with AVX2 (the entered
 * mask from a mask register with AVX-512 VL), SSE rows (an 8-wide row as two halves) on
 * the x86-64 baseline, plain C elsewhere or with RAY_NO_SSE. Included by the single-ray
 * kernels and the packet kernels of every set, so they all run one copy of the
 * arithmetic and enter the same boxes. Private to core.
 *
 * ray__box4 / ray__box8 return bit c set when child c is entered in the window
 * [tmin, tmax] (both in the box distances of ray__box_ray: t * t_scale), with tn[c] its
 * entry distance. New distances come first in max/min, so the NaN of 0 * inf (a ray
 * lying in a slab's plane) leaves the running window; the far distance is widened by
 * RAY__PAD (Ize 2013). An empty slot's box (min +FLT_MAX, max -FLT_MAX) gives near > far
 * on every axis, whatever the ray. */
#ifndef CORE_RAYCAST_BOX_H
#define CORE_RAYCAST_BOX_H

#include "raycast_internal.h"

#if defined(__SSE2__) && !defined(RAY_NO_SSE)
#include <immintrin.h>

/* Children h..h+3 of a node whose bounds rows are `rows` (4 or 8 floats apart). */
static inline unsigned ray__box_quad(const ray__box_ray *br, const float *rows, int stride,
                                     int h, float tmin, float tmax, float *tn) {
    __m128 near = _mm_set1_ps(tmin), far = _mm_set1_ps(tmax);
    for (int k = 0; k < 3; ++k) {
        __m128 lo = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(rows + stride * br->near_row[k] + h),
                                          _mm_set1_ps(br->org_near[k])),
                               _mm_set1_ps(br->inv[k]));
        __m128 hi = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(rows + stride * br->far_row[k] + h),
                                          _mm_set1_ps(br->org_far[k])),
                               _mm_set1_ps(br->inv[k]));
        near = _mm_max_ps(lo, near); /* NaN in lo: keeps near */
        far = _mm_min_ps(hi, far);
    }
    far = _mm_mul_ps(far, _mm_set1_ps(RAY__PAD));
    _mm_storeu_ps(tn + h, near);
    return (unsigned)_mm_movemask_ps(_mm_cmple_ps(near, far)) << h;
}

static inline unsigned ray__box4(const ray__box_ray *br, const ray__node4 *n, float tmin,
                                 float tmax, float *tn) {
    return ray__box_quad(br, n->bounds[0], 4, 0, tmin, tmax, tn);
}

#if defined(__AVX2__)
static inline unsigned ray__box8(const ray__box_ray *br, const ray__node8 *n, float tmin,
                                 float tmax, float *tn) {
    __m256 near = _mm256_set1_ps(tmin), far = _mm256_set1_ps(tmax);
    for (int k = 0; k < 3; ++k) {
        __m256 lo = _mm256_mul_ps(_mm256_sub_ps(_mm256_load_ps(n->bounds[br->near_row[k]]),
                                                _mm256_set1_ps(br->org_near[k])),
                                  _mm256_set1_ps(br->inv[k]));
        __m256 hi = _mm256_mul_ps(_mm256_sub_ps(_mm256_load_ps(n->bounds[br->far_row[k]]),
                                                _mm256_set1_ps(br->org_far[k])),
                                  _mm256_set1_ps(br->inv[k]));
        near = _mm256_max_ps(lo, near); /* NaN in lo: keeps near */
        far = _mm256_min_ps(hi, far);
    }
    far = _mm256_mul_ps(far, _mm256_set1_ps(RAY__PAD));
    _mm256_storeu_ps(tn, near);
#if defined(__AVX512F__) && defined(__AVX512VL__)
    return (unsigned)_mm256_cmp_ps_mask(near, far, _CMP_LE_OQ);
#else
    return (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(near, far, _CMP_LE_OQ));
#endif
}
#else
static inline unsigned ray__box8(const ray__box_ray *br, const ray__node8 *n, float tmin,
                                 float tmax, float *tn) {
    return ray__box_quad(br, n->bounds[0], 8, 0, tmin, tmax, tn) |
           ray__box_quad(br, n->bounds[0], 8, 4, tmin, tmax, tn);
}
#endif

#else
/* Children 0..width-1 of a node whose bounds rows are `rows` (width floats apart). */
static inline unsigned ray__box_rows(const ray__box_ray *br, const float *rows, int width,
                                     float tmin, float tmax, float *tn) {
    unsigned mask = 0;
    for (int c = 0; c < width; ++c) {
        float near = tmin, far = tmax;
        for (int k = 0; k < 3; ++k) {
            float lo = (rows[width * br->near_row[k] + c] - br->org_near[k]) * br->inv[k];
            float hi = (rows[width * br->far_row[k] + c] - br->org_far[k]) * br->inv[k];
            near = lo > near ? lo : near; /* NaN in lo: keeps near */
            far = hi < far ? hi : far;
        }
        tn[c] = near;
        mask |= (unsigned)(near <= far * RAY__PAD) << c;
    }
    return mask;
}

static inline unsigned ray__box4(const ray__box_ray *br, const ray__node4 *n, float tmin,
                                 float tmax, float *tn) {
    return ray__box_rows(br, n->bounds[0], 4, tmin, tmax, tn);
}

static inline unsigned ray__box8(const ray__box_ray *br, const ray__node8 *n, float tmin,
                                 float tmax, float *tn) {
    return ray__box_rows(br, n->bounds[0], 8, tmin, tmax, tn);
}
#endif

#endif
