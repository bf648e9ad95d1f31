/* Traversal of the 4-wide flattened BVH: the four child boxes of a node are tested at
 * once (SSE2, the x86-64 baseline, or plain C), the children entered are visited
 * nearest first (closest hit) or in slot order (any hit).
 *
 * The slab test is the one of raycast_traverse.c, with the near and far planes picked
 * per ray: for a positive direction (sign bit of inv = 1/dir clear) the near plane is
 * the min row, else the max row. New distances come first in max/min, so the NaN of
 * 0 * inf (a ray lying in a slab's plane) leaves the running window; the far distance
 * is widened by RAY__PAD. An unused slot's empty box (min +FLT_MAX, max -FLT_MAX) gives
 * near > far on every axis, whatever the ray. */
#include "core/raycast.h"
#include "raycast_internal.h"

#include <float.h>
#include <math.h>

/* RAY_NO_SSE forces the plain C path (to test it on x86-64). */
#if defined(__SSE2__) && !defined(RAY_NO_SSE)
#include <emmintrin.h>
#define RAY_SSE 1
#else
#define RAY_SSE 0
#endif

/* Per-ray constants of the box test. */
typedef struct box_ray4 {
#if RAY_SSE
    __m128 org_near[3], org_far[3], inv[3];
#else
    float org_near[3], org_far[3], inv[3];
#endif
    int near_row[3], far_row[3]; /* rows of ray__node4.bounds */
} box_ray4;

static void box_setup4(const ray *r, const ray__aux *aux, box_ray4 *br) {
    for (int k = 0; k < 3; ++k) {
        float inv = 1.0f / r->dir[k]; /* +-inf for +-0 */
        /* The min row is tested from org_lo, the max row from org_hi (ray__aux). */
        float on = signbit(inv) ? aux->org_hi[k] : aux->org_lo[k];
        float of = signbit(inv) ? aux->org_lo[k] : aux->org_hi[k];
#if RAY_SSE
        br->org_near[k] = _mm_set1_ps(on);
        br->org_far[k] = _mm_set1_ps(of);
        br->inv[k] = _mm_set1_ps(inv);
#else
        br->org_near[k] = on;
        br->org_far[k] = of;
        br->inv[k] = inv;
#endif
        br->near_row[k] = 2 * k + (signbit(inv) ? 1 : 0);
        br->far_row[k] = 2 * k + (signbit(inv) ? 0 : 1);
    }
}

/* Bit c of the result: child c is entered; tn[c] its entry distance. */
static inline int box4(const box_ray4 *br, const ray__node4 *n, float tmin, float tmax,
                       float tn[4]) {
#if RAY_SSE
    __m128 near = _mm_set1_ps(tmin), far = _mm_set1_ps(tmax);
    for (int k = 0; k < 3; ++k) {
        __m128 lo =
            _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n->bounds[br->near_row[k]]), br->org_near[k]),
                       br->inv[k]);
        __m128 hi =
            _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n->bounds[br->far_row[k]]), br->org_far[k]),
                       br->inv[k]);
        near = _mm_max_ps(lo, near); /* NaN in lo: keeps near */
        far = _mm_min_ps(hi, far);
    }
    far = _mm_mul_ps(far, _mm_set1_ps(RAY__PAD));
    _mm_storeu_ps(tn, near);
    return _mm_movemask_ps(_mm_cmple_ps(near, far));
#else
    int mask = 0;
    for (int c = 0; c < 4; ++c) {
        float near = tmin, far = tmax;
        for (int k = 0; k < 3; ++k) {
            float lo = (n->bounds[br->near_row[k]][c] - br->org_near[k]) * br->inv[k];
            float hi = (n->bounds[br->far_row[k]][c] - br->org_far[k]) * br->inv[k];
            near = lo > near ? lo : near;
            far = hi < far ? hi : far;
        }
        tn[c] = near;
        mask |= (near <= far * RAY__PAD) << c;
    }
    return mask;
#endif
}

/* Index of the lowest set bit of a non-zero 4-bit mask. */
static inline int lowest_bit(int mask) {
    static const signed char first[16] = {-1, 0, 1, 0, 2, 0, 1, 0, 3, 0, 1, 0, 2, 0, 1, 0};
    return first[mask & 15];
}

static inline void push(ray__entry *stack, size_t *sp, const ray__node4 *n, int c,
                        const float tn[4]) {
    stack[*sp].ref = n->ref[c];
    stack[*sp].count = n->count[c];
    stack[*sp].tnear = tn[c];
    ++*sp;
}

/* Pushes the children in mask (non-zero) except the nearest, farthest first so that the
 * next nearest is on top; returns the nearest. */
static inline int push_all_but_nearest(ray__entry *stack, size_t *sp, const ray__node4 *n, int mask,
                                       const float tn[4]) {
    int c0 = lowest_bit(mask);
    mask &= mask - 1;
    if (mask == 0) {
        return c0;
    }
    int c1 = lowest_bit(mask);
    mask &= mask - 1;
    if (mask == 0) { /* two: the common case */
        if (tn[c1] < tn[c0]) {
            int c = c0;
            c0 = c1;
            c1 = c;
        }
        push(stack, sp, n, c1, tn);
        return c0;
    }
    int c[4] = {c0, c1, lowest_bit(mask), 0}; /* three or four: insertion sort, descending */
    mask &= mask - 1;
    int k = 3;
    if (mask != 0) {
        c[k++] = lowest_bit(mask);
    }
    for (int i = 1; i < k; ++i) {
        int x = c[i], j = i;
        while (j > 0 && tn[c[j - 1]] < tn[x]) {
            c[j] = c[j - 1];
            --j;
        }
        c[j] = x;
    }
    for (int i = 0; i + 1 < k; ++i) {
        push(stack, sp, n, c[i], tn);
    }
    return c[k - 1];
}

bool ray__intersect4(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                     ray_hit *hit, ray_counters *cnt) {
    ray__hit_miss(hit);
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    box_ray4 br;
    box_setup4(r, aux, &br);
    ray_hit best = {tmax, 0.0f, 0.0f, RAY_NO_HIT};
    uint64_t visits = 0, tests = 0;
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    for (;;) {
        if (count == RAY__INNER) {
            const ray__node4 *n = &rb->nodes4[ref];
            float tn[4];
            ++visits;
            int mask = box4(&br, n, tmin, best.t, tn);
            if (mask != 0) {
                int c = push_all_but_nearest(stack, &sp, n, mask, tn);
                ref = n->ref[c];
                count = n->count[c];
                continue;
            }
        } else if (count > 0) {
            tests += count;
            ray__leaf_closest(aux, rb->tris + ref, count, tmin, &best);
        }
        for (;;) { /* pop the next child still nearer than the best hit */
            if (sp == 0) {
                goto done;
            }
            --sp;
            if (stack[sp].tnear <= best.t * RAY__PAD) {
                ref = stack[sp].ref;
                count = stack[sp].count;
                break;
            }
        }
    }
done:
    if (cnt) {
        cnt->node_visits += visits;
        cnt->tri_tests += tests;
    }
    if (best.prim_idx == RAY_NO_HIT) {
        return false;
    }
    *hit = best;
    return true;
}

bool ray__occluded4(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                    ray_counters *cnt) {
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    box_ray4 br;
    box_setup4(r, aux, &br);
    const ray__tri_ray tr = aux->tr;
    uint64_t visits = 0, tests = 0;
    bool found = false;
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    for (;;) {
        if (count == RAY__INNER) {
            const ray__node4 *n = &rb->nodes4[ref];
            float tn[4];
            ++visits;
            int mask = box4(&br, n, tmin, tmax, tn);
            if (mask != 0) { /* enter the first, push the others */
                int c0 = lowest_bit(mask);
                mask &= mask - 1;
                while (mask != 0) {
                    push(stack, &sp, n, lowest_bit(mask), tn);
                    mask &= mask - 1;
                }
                ref = n->ref[c0];
                count = n->count[c0];
                continue;
            }
        } else if (count > 0) {
            tests += count;
            if (ray__tri_any(&tr, rb->tris + ref, count, tmin, tmax)) {
                found = true;
                break;
            }
        }
        if (sp == 0) {
            break;
        }
        --sp;
        ref = stack[sp].ref;
        count = stack[sp].count;
    }
    if (cnt) {
        cnt->node_visits += visits;
        cnt->tri_tests += tests;
    }
    return found;
}
