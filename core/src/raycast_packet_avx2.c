/* The packet kernels with AVX2: each ray's test of a node is the single-ray test of
 * raycast_box.h for this set (a 256-bit row at width 8, SSE at width 4), so the same
 * boxes are entered. Lane gathers and the stack cull are one AVX2 instruction each. Built with -mavx2 and
 * -ffp-contract=off (no FMA: a fused multiply-add rounds differently) and run only when
 * rb->isa is AVX2 or better. */
#include "raycast_box.h"
#include "tri_watertight4.h"
#include "raycast_packet_internal.h"

#if defined(__AVX2__)
static inline unsigned pkt_le8(const float a[8], const float b[8]) {
    return (unsigned)_mm256_movemask_ps(
        _mm256_cmp_ps(_mm256_loadu_ps(a), _mm256_loadu_ps(b), _CMP_LE_OQ));
}

static inline void pkt_column8(float tn[8][8], int c, float out[8]) {
    const __m256i rows = _mm256_setr_epi32(0, 8, 16, 24, 32, 40, 48, 56);
    _mm256_storeu_ps(out, _mm256_i32gather_ps(&tn[0][c], rows, 4));
}

/* The ray-lane test (raycast_packet_internal.h): for a packet whose rays share their
 * direction signs, the planes each ray meets first are the same rows for all, so one
 * child's box is tested against eight rays with broadcast bounds and each ray's
 * constants in its lane: the arithmetic of box8, ray by ray, without its per-ray
 * addressing, and the entry distances come out per child, as the stack keeps them. */
typedef struct pkt_lanes {
    __m256 org_near[3], org_far[3], inv[3], tmin;
    int near_row[3], far_row[3]; /* rows of the node's bounds, for every ray */
} pkt_lanes;

static void pkt_lanes_setup(const ray__pkt *p, pkt_lanes *pl) {
    float on[3][8] = {{0}}, of[3][8] = {{0}}, inv[3][8] = {{0}}, tmin[8] = {0};
    const float *d0 = p->r[__builtin_ctz(p->live)].dir;
    for (unsigned a = p->live; a != 0; a &= a - 1) {
        int l = __builtin_ctz(a);
        const ray__aux *aux = &p->aux[l];
        for (int k = 0; k < 3; ++k) {
            inv[k][l] = 1.0f / p->r[l].dir[k]; /* +-inf for +-0 */
            bool neg = signbit(inv[k][l]);
            on[k][l] = neg ? aux->org_hi[k] : aux->org_lo[k];
            of[k][l] = neg ? aux->org_lo[k] : aux->org_hi[k];
        }
        tmin[l] = p->tmin[l];
    }
    for (int k = 0; k < 3; ++k) {
        bool neg = signbit(d0[k]); /* that of 1/d: the same for every live ray */
        pl->org_near[k] = _mm256_loadu_ps(on[k]);
        pl->org_far[k] = _mm256_loadu_ps(of[k]);
        pl->inv[k] = _mm256_loadu_ps(inv[k]);
        pl->near_row[k] = 2 * k + (neg ? 1 : 0);
        pl->far_row[k] = 2 * k + (neg ? 0 : 1);
    }
    pl->tmin = _mm256_loadu_ps(tmin);
}

/* One axis of the slab test of one child (near and far planes broadcast) for all rays. */
static inline void slab(__m256 bn, __m256 bf, const pkt_lanes *pl, int k, __m256 *near,
                        __m256 *far) {
    __m256 lo = _mm256_mul_ps(_mm256_sub_ps(bn, pl->org_near[k]), pl->inv[k]);
    __m256 hi = _mm256_mul_ps(_mm256_sub_ps(bf, pl->org_far[k]), pl->inv[k]);
    *near = _mm256_max_ps(lo, *near); /* NaN in lo: keeps near */
    *far = _mm256_min_ps(hi, *far);
}

static inline unsigned pkt_lanes_node(const void *pl_v, const void *node, uint32_t w,
                                      const float *far_in, unsigned act, float tn[8][8],
                                      unsigned lanes[8]) {
    const pkt_lanes *pl = pl_v;
    const float *rn[3], *rf[3];
    unsigned kids; /* non-empty children: empty slots and all-degenerate leaves skipped */
    if (w == 8) {
        const ray__node8 *n = node;
        for (int k = 0; k < 3; ++k) {
            rn[k] = n->bounds[pl->near_row[k]];
            rf[k] = n->bounds[pl->far_row[k]];
        }
        __m256i zero = _mm256_cmpeq_epi32(
            _mm256_loadu_si256((const __m256i *)(const void *)n->count), _mm256_setzero_si256());
        kids = ~(unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(zero)) & 0xffu;
    } else {
        const ray__node4 *n = node;
        for (int k = 0; k < 3; ++k) {
            rn[k] = n->bounds[pl->near_row[k]];
            rf[k] = n->bounds[pl->far_row[k]];
        }
        __m128i zero = _mm_cmpeq_epi32(_mm_loadu_si128((const __m128i *)(const void *)n->count),
                                       _mm_setzero_si128());
        kids = ~(unsigned)_mm_movemask_ps(_mm_castsi128_ps(zero)) & 0xfu;
    }
    const __m256 far0 = _mm256_loadu_ps(far_in), pad = _mm256_set1_ps(RAY__PAD);
    const float *rn0 = rn[0], *rn1 = rn[1], *rn2 = rn[2], *rf0 = rf[0], *rf1 = rf[1],
                *rf2 = rf[2];
    unsigned any = 0;
    for (; kids != 0; kids &= kids - 1) {
        int c = __builtin_ctz(kids);
        __m256 near = pl->tmin, far = far0;
        slab(_mm256_broadcast_ss(rn0 + c), _mm256_broadcast_ss(rf0 + c), pl, 0, &near, &far);
        slab(_mm256_broadcast_ss(rn1 + c), _mm256_broadcast_ss(rf1 + c), pl, 1, &near, &far);
        slab(_mm256_broadcast_ss(rn2 + c), _mm256_broadcast_ss(rf2 + c), pl, 2, &near, &far);
        far = _mm256_mul_ps(far, pad);
        _mm256_storeu_ps(tn[c], near);
        unsigned m = (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(near, far, _CMP_LE_OQ)) & act;
        lanes[c] = m;
        any |= (unsigned)(m != 0) << c;
    }
    return any;
}

#define RAY__PKT_LANES 1
#define RAY__PKT_ISA   avx2
#define RAY__PKT_TRI_CLOSEST ray__tri_closest4
#define RAY__PKT_TRI_ANY     ray__tri_any4
#include "raycast_packet_internal.h"
#else
/* Not built for AVX2 (another architecture): rb->isa is never AVX2 there. */
void ray__pkt_intersect_avx2(const ray_bvh *rb, const ray__pkt *p, ray__pkt_entry *stack,
                             ray_hit *best, ray_counters *cnt) {
    ray__pkt_intersect_sse2(rb, p, stack, best, cnt);
}
void ray__pkt_occluded_avx2(const ray_bvh *rb, const ray__pkt *p, ray__pkt_entry *stack,
                            uint8_t *occluded, ray_counters *cnt) {
    ray__pkt_occluded_sse2(rb, p, stack, occluded, cnt);
}
#endif
