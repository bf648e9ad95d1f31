/* Four-float lanes for box min/max work: SSE where the compiler targets it (every
 * x86-64), plain C otherwise. Private to core. */
#ifndef CORE_SIMD_INTERNAL_H
#define CORE_SIMD_INTERNAL_H

#if defined(__SSE2__)
#include <emmintrin.h>

typedef __m128 bo_v4;

static inline bo_v4 bo_v4_load3(const float *p) {
    return _mm_set_ps(0.0f, p[2], p[1], p[0]);
}
static inline bo_v4 bo_v4_splat(float f) {
    return _mm_set1_ps(f);
}
static inline bo_v4 bo_v4_min(bo_v4 a, bo_v4 b) {
    return _mm_min_ps(a, b);
}
static inline bo_v4 bo_v4_max(bo_v4 a, bo_v4 b) {
    return _mm_max_ps(a, b);
}
static inline void bo_v4_store(float *p, bo_v4 v) {
    _mm_storeu_ps(p, v);
}
static inline bo_v4 bo_v4_set3(float x, float y, float z) {
    return _mm_set_ps(0.0f, z, y, x);
}
/* Bin indices of the centroid of [lo, hi] for three axes at once:
 * clamp((0.5 lo + 0.5 hi - cmin) * scale, 0, n_bins - 1), truncated. */
static inline void bo_v4_bin3(bo_v4 lo, bo_v4 hi, bo_v4 cmin, bo_v4 scale, bo_v4 last_bin,
                              int out[4]) {
    __m128 half = _mm_set1_ps(0.5f);
    __m128 c = _mm_add_ps(_mm_mul_ps(lo, half), _mm_mul_ps(hi, half));
    __m128 k = _mm_mul_ps(_mm_sub_ps(c, cmin), scale);
    k = _mm_max_ps(_mm_min_ps(k, last_bin), _mm_setzero_ps());
    _mm_storeu_si128((__m128i *)(void *)out, _mm_cvttps_epi32(k));
}
#else
typedef struct bo_v4 {
    float v[4];
} bo_v4;

static inline bo_v4 bo_v4_load3(const float *p) {
    bo_v4 r = {{p[0], p[1], p[2], 0.0f}};
    return r;
}
static inline bo_v4 bo_v4_splat(float f) {
    bo_v4 r = {{f, f, f, f}};
    return r;
}
static inline bo_v4 bo_v4_min(bo_v4 a, bo_v4 b) {
    for (int k = 0; k < 4; ++k) {
        a.v[k] = a.v[k] < b.v[k] ? a.v[k] : b.v[k];
    }
    return a;
}
static inline bo_v4 bo_v4_max(bo_v4 a, bo_v4 b) {
    for (int k = 0; k < 4; ++k) {
        a.v[k] = a.v[k] > b.v[k] ? a.v[k] : b.v[k];
    }
    return a;
}
static inline void bo_v4_store(float *p, bo_v4 v) {
    for (int k = 0; k < 4; ++k) {
        p[k] = v.v[k];
    }
}
static inline bo_v4 bo_v4_set3(float x, float y, float z) {
    bo_v4 r = {{x, y, z, 0.0f}};
    return r;
}
static inline void bo_v4_bin3(bo_v4 lo, bo_v4 hi, bo_v4 cmin, bo_v4 scale, bo_v4 last_bin,
                              int out[4]) {
    for (int a = 0; a < 4; ++a) {
        float k = ((0.5f * lo.v[a] + 0.5f * hi.v[a]) - cmin.v[a]) * scale.v[a];
        k = k < last_bin.v[a] ? k : last_bin.v[a];
        k = k > 0.0f ? k : 0.0f;
        out[a] = (int)k;
    }
}
#endif

#endif
