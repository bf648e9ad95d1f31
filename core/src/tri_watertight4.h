/* The watertight test of tri_watertight.c on four triangles of a leaf at once, in AVX2
 * double lanes, for the kernels built with AVX2 (raycast_traverse8_avx2.c,
 * raycast_traverse8_avx512.c, raycast_packet_avx2.c). Every lane runs the scalar test's
 * operations in the scalar test's order (built without FMA contraction), so every t, u
 * and v is the scalar one, bit for bit; the lanes' results are then taken in slot order
 * with the scalar rule. The scalar test stops at the second edge when its sign already
 * differs; the lanes compute the third edge too and reject the same triangles by the
 * full sign check, which includes that case. Private to core. */
#ifndef CORE_TRI_WATERTIGHT4_H
#define CORE_TRI_WATERTIGHT4_H

#include "raycast_internal.h"

#if defined(__AVX2__)
#include <immintrin.h>

/* Lane j of the result: triangle tris[min(j, n - 1)], coordinate `off` (0..8). */
static inline __m256d ray__tri4_coord(const ray__tri *tris, uint32_t n, int off) {
    uint32_t last = n - 1;
    return _mm256_cvtps_pd(_mm_setr_ps(tris[0].v[off], tris[last < 1 ? last : 1].v[off],
                                       tris[last < 2 ? last : 2].v[off],
                                       tris[last < 3 ? last : 3].v[off]));
}

/* The edge functions and scaled distance of tris[0..min(n, 4)) (n >= 1): returns the
 * mask of lanes the scalar edge_test accepts, with t = t_num / det rounded to float in
 * tf, and ev, ew, det for the barycentrics. */
static inline unsigned ray__tri4_edges(const ray__tri_ray *r, const ray__tri *tris, uint32_t n,
                                       float tf[4], double ev_out[4], double ew_out[4],
                                       double det_out[4]) {
    const __m256d ox = _mm256_set1_pd(r->org[r->kx]), oy = _mm256_set1_pd(r->org[r->ky]);
    const __m256d oz = _mm256_set1_pd(r->org[r->kz]);
    const __m256d sx = _mm256_set1_pd(r->sx), sy = _mm256_set1_pd(r->sy);
    const __m256d ax0 = _mm256_sub_pd(ray__tri4_coord(tris, n, r->kx), ox);
    const __m256d ay0 = _mm256_sub_pd(ray__tri4_coord(tris, n, r->ky), oy);
    const __m256d az0 = _mm256_sub_pd(ray__tri4_coord(tris, n, r->kz), oz);
    const __m256d bx0 = _mm256_sub_pd(ray__tri4_coord(tris, n, 3 + r->kx), ox);
    const __m256d by0 = _mm256_sub_pd(ray__tri4_coord(tris, n, 3 + r->ky), oy);
    const __m256d bz0 = _mm256_sub_pd(ray__tri4_coord(tris, n, 3 + r->kz), oz);
    const __m256d cx0 = _mm256_sub_pd(ray__tri4_coord(tris, n, 6 + r->kx), ox);
    const __m256d cy0 = _mm256_sub_pd(ray__tri4_coord(tris, n, 6 + r->ky), oy);
    const __m256d cz0 = _mm256_sub_pd(ray__tri4_coord(tris, n, 6 + r->kz), oz);
    const __m256d ax = _mm256_sub_pd(ax0, _mm256_mul_pd(sx, az0));
    const __m256d ay = _mm256_sub_pd(ay0, _mm256_mul_pd(sy, az0));
    const __m256d bx = _mm256_sub_pd(bx0, _mm256_mul_pd(sx, bz0));
    const __m256d by = _mm256_sub_pd(by0, _mm256_mul_pd(sy, bz0));
    const __m256d cx = _mm256_sub_pd(cx0, _mm256_mul_pd(sx, cz0));
    const __m256d cy = _mm256_sub_pd(cy0, _mm256_mul_pd(sy, cz0));
    const __m256d eu = _mm256_sub_pd(_mm256_mul_pd(cx, by), _mm256_mul_pd(cy, bx));
    const __m256d ev = _mm256_sub_pd(_mm256_mul_pd(ax, cy), _mm256_mul_pd(ay, cx));
    const __m256d ew = _mm256_sub_pd(_mm256_mul_pd(bx, ay), _mm256_mul_pd(by, ax));
    const __m256d zero = _mm256_setzero_pd();
    const __m256d neg = _mm256_or_pd(_mm256_or_pd(_mm256_cmp_pd(eu, zero, _CMP_LT_OQ),
                                                  _mm256_cmp_pd(ev, zero, _CMP_LT_OQ)),
                                     _mm256_cmp_pd(ew, zero, _CMP_LT_OQ));
    const __m256d pos = _mm256_or_pd(_mm256_or_pd(_mm256_cmp_pd(eu, zero, _CMP_GT_OQ),
                                                  _mm256_cmp_pd(ev, zero, _CMP_GT_OQ)),
                                     _mm256_cmp_pd(ew, zero, _CMP_GT_OQ));
    const __m256d det = _mm256_add_pd(_mm256_add_pd(eu, ev), ew);
    const __m256d reject = _mm256_or_pd(_mm256_and_pd(neg, pos),
                                        _mm256_cmp_pd(det, zero, _CMP_EQ_OQ));
    const __m256d t_num = _mm256_mul_pd(
        _mm256_set1_pd(r->sz),
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(eu, az0), _mm256_mul_pd(ev, bz0)),
                      _mm256_mul_pd(ew, cz0)));
    _mm_storeu_ps(tf, _mm256_cvtpd_ps(_mm256_div_pd(t_num, det)));
    _mm256_storeu_pd(ev_out, ev);
    _mm256_storeu_pd(ew_out, ew);
    _mm256_storeu_pd(det_out, det);
    unsigned lanes = n >= 4 ? 15u : (1u << n) - 1u;
    return lanes & ~(unsigned)_mm256_movemask_pd(reject);
}

/* ray__tri_closest, four triangles at a time. */
static inline bool ray__tri_closest4(const ray__tri_ray *tr, const ray__tri *tris, uint32_t n,
                                     float tmin, ray_hit *best) {
    bool changed = false;
    for (uint32_t i = 0; i < n; i += 4) {
        float tf[4];
        double ev[4], ew[4], det[4];
        unsigned acc = ray__tri4_edges(tr, tris + i, n - i, tf, ev, ew, det);
        for (; acc != 0; acc &= acc - 1) {
            int j = __builtin_ctz(acc);
            const float t = tf[j] + 0.0f; /* -0 becomes +0 */
            if (!(t >= tmin && t <= best->t) ||
                (t == best->t && tris[i + j].prim_idx > best->prim_idx)) {
                continue; /* an exact tie: the lower id wins, as in ray__tri_closest */
            }
            best->t = t;
            best->u = (float)(ev[j] / det[j]);
            best->v = (float)(ew[j] / det[j]);
            best->prim_idx = tris[i + j].prim_idx;
            changed = true;
        }
    }
    return changed;
}

/* ray__tri_any, four triangles at a time. */
static inline bool ray__tri_any4(const ray__tri_ray *tr, const ray__tri *tris, uint32_t n,
                                 float tmin, float tmax) {
    for (uint32_t i = 0; i < n; i += 4) {
        float tf[4];
        double ev[4], ew[4], det[4];
        unsigned acc = ray__tri4_edges(tr, tris + i, n - i, tf, ev, ew, det);
        for (; acc != 0; acc &= acc - 1) {
            int j = __builtin_ctz(acc);
            if (tf[j] >= tmin && tf[j] <= tmax) {
                return true;
            }
        }
    }
    return false;
}
#endif

#endif
