/* The packet kernels on the x86-64 baseline (plain C elsewhere, or with RAY_NO_SSE):
 * each ray tests a node's boxes with the single-ray tests of raycast_box.h, so the same
 * boxes are entered as by the single-ray kernels. The fallback of raycast_packet_avx2.c,
 * with the same hits. */
#include "raycast_box.h"
#include "raycast_packet_internal.h"

#if defined(__SSE2__) && !defined(RAY_NO_SSE)
static inline unsigned pkt_le8(const float a[8], const float b[8]) {
    unsigned lo = (unsigned)_mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(a), _mm_loadu_ps(b)));
    unsigned hi =
        (unsigned)_mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(a + 4), _mm_loadu_ps(b + 4)));
    return lo | hi << 4;
}
#else
static inline unsigned pkt_le8(const float a[8], const float b[8]) {
    unsigned mask = 0;
    for (int l = 0; l < 8; ++l) {
        mask |= (unsigned)(a[l] <= b[l]) << l;
    }
    return mask;
}
#endif

static inline void pkt_column8(float tn[8][8], int c, float out[8]) {
    for (int l = 0; l < 8; ++l) {
        out[l] = tn[l][c];
    }
}

#define RAY__PKT_LANES 0 /* per-ray box tests only */
#define RAY__PKT_ISA   sse2
#include "raycast_packet_internal.h"
