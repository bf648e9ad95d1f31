/* The single-ray entry points (stack choice, brute-force fallback), ray checks, and the
 * traversal of the binary flattened BVH (width 2): closest hit and any hit, with the
 * two-box slab test of each node done four lanes at a time (SSE2, the x86-64 baseline)
 * or in plain C. The 4-wide kernels are in raycast_traverse4.c.
 *
 * Slab test, per axis k and child c: the entry and exit distances are
 * (near plane - org) * inv and (far plane - org) * inv, where the near plane is the min
 * for a positive direction and the max for a negative one (chosen by the sign bit of
 * inv = 1/dir, so -0 counts as negative and 1/-0 = -inf). They are folded into the
 * window as near = max(t, near) and far = min(t, far) with the new value first: a NaN
 * (0 * inf, from a ray lying in the slab's plane) leaves the running value, which makes
 * such a slab count as "the whole line". A box is entered when near <= far * PAD, PAD =
 * 1 + 4 gamma_3 (Ize, "Robust BVH Ray Traversal", JCGT 2013): three rounded operations
 * per distance cannot make the test miss a box the exact ray meets, nor lose a triangle
 * whose rounded t ties with the best one. */
#include "core/raycast.h"
#include "raycast_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

/* RAY_NO_SSE forces the plain C path (to test it on x86-64). */
#if defined(__SSE2__) && !defined(RAY_NO_SSE)
#include <emmintrin.h>
#define RAY_SSE 1
#else
#define RAY_SSE 0
#endif

#define PAD RAY__PAD

bool ray__prepare(const ray *r, float *tmin, float *tmax) {
    bool nonzero = false;
    for (int k = 0; k < 3; ++k) {
        if (!isfinite(r->org[k]) || !isfinite(r->dir[k])) {
            return false;
        }
        nonzero = nonzero || r->dir[k] != 0.0f;
    }
    if (!nonzero || isnan(r->tmin) || isnan(r->tmax)) {
        return false;
    }
    *tmin = r->tmin > 0.0f ? r->tmin : 0.0f;
    *tmax = r->tmax < FLT_MAX ? r->tmax : FLT_MAX;
    return *tmin <= *tmax;
}

bool ray__leaf_closest(const ray__aux *aux, const ray__tri *tris, uint32_t n, float tmin,
                       ray_hit *best) {
    if (aux->test == NULL) {
        return ray__tri_closest(&aux->tr, tris, n, tmin, best);
    }
    bool changed = false;
    for (uint32_t i = 0; i < n; ++i) {
        float t;
        uint32_t id = tris[i].prim_idx;
        if (!aux->test(aux->test_ctx, id, tmin, best->t, &t) || !(t >= tmin && t <= best->t) ||
            (t == best->t && id > best->prim_idx)) {
            continue;
        }
        *best = (ray_hit){t, 0.0f, 0.0f, id};
        changed = true;
    }
    return changed;
}

void ray__aux_plain(const ray *r, ray__aux *aux) {
    aux->test = NULL;
    aux->test_ctx = NULL;
    ray__tri_setup(r->org, r->dir, &aux->tr);
    for (int k = 0; k < 3; ++k) {
        aux->org_lo[k] = aux->org_hi[k] = r->org[k];
    }
}

bool ray__aux_precise(const ray_precise *rp, ray *r, ray__aux *aux) {
    for (int k = 0; k < 3; ++k) {
        if (!isfinite(rp->org[k]) || fabs(rp->org[k]) > (double)FLT_MAX) {
            return false;
        }
        r->org[k] = (float)rp->org[k];
        r->dir[k] = rp->dir[k];
    }
    r->tmin = rp->tmin;
    r->tmax = rp->tmax;
    ray__aux_plain(r, aux);
    for (int k = 0; k < 3; ++k) {
        aux->tr.org[k] = rp->org[k];
        if ((double)r->org[k] != rp->org[k]) {
            /* Rounding moved the origin by at most half an ulp: 2 ulp of slack (at a
             * binade edge org +- 2 ulp rounds to at least 1 ulp away) covers it. */
            float a = fabsf(r->org[k]);
            float ulp = nextafterf(a, INFINITY) - a;
            aux->org_lo[k] = r->org[k] + 2.0f * ulp;
            aux->org_hi[k] = r->org[k] - 2.0f * ulp;
        }
    }
    return true;
}

/* Per-ray constants of the box test. */
typedef struct box_ray {
#if RAY_SSE
    __m128 org[3], inv[3], neg[3]; /* org lanes: the min planes' origin twice, the max's */
#else
    float org_near[3], org_far[3], inv[3];
    int near_off[3]; /* 0: near plane is the min (lanes 0, 1); 2: the max */
#endif
} box_ray;

static void box_setup(const ray *r, const ray__aux *aux, box_ray *br) {
    for (int k = 0; k < 3; ++k) {
        float inv = 1.0f / r->dir[k]; /* +-inf for +-0 */
#if RAY_SSE
        br->org[k] = _mm_set_ps(aux->org_hi[k], aux->org_hi[k], aux->org_lo[k], aux->org_lo[k]);
        br->inv[k] = _mm_set1_ps(inv);
        br->neg[k] = _mm_castsi128_ps(_mm_set1_epi32(signbit(inv) ? -1 : 0));
#else
        br->inv[k] = inv;
        br->near_off[k] = signbit(inv) ? 2 : 0;
        br->org_near[k] = signbit(inv) ? aux->org_hi[k] : aux->org_lo[k];
        br->org_far[k] = signbit(inv) ? aux->org_lo[k] : aux->org_hi[k];
#endif
    }
}

/* Tests both children of n against [tmin, tmax]: bit c of the result is set when child c
 * is entered, and tn[c] is its entry distance. */
static inline int box2(const box_ray *br, const ray__node *n, float tmin, float tmax, float tn[4]) {
#if RAY_SSE
    __m128 near = _mm_set1_ps(tmin), far = _mm_set1_ps(tmax);
    for (int k = 0; k < 3; ++k) {
        __m128 t = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n->bounds[k]), br->org[k]), br->inv[k]);
        __m128 s = _mm_shuffle_ps(t, t, _MM_SHUFFLE(1, 0, 3, 2));
        t = _mm_or_ps(_mm_and_ps(br->neg[k], s), _mm_andnot_ps(br->neg[k], t));
        near = _mm_max_ps(t, near); /* NaN in t: keeps near */
        far = _mm_min_ps(t, far);
    }
    __m128 f = _mm_mul_ps(_mm_movehl_ps(far, far), _mm_set1_ps(PAD));
    _mm_storeu_ps(tn, near);
    return _mm_movemask_ps(_mm_cmple_ps(near, f)) & 3;
#else
    int mask = 0;
    for (int c = 0; c < 2; ++c) {
        float near = tmin, far = tmax;
        for (int k = 0; k < 3; ++k) {
            float lo = (n->bounds[k][c + br->near_off[k]] - br->org_near[k]) * br->inv[k];
            float hi = (n->bounds[k][c + 2 - br->near_off[k]] - br->org_far[k]) * br->inv[k];
            near = lo > near ? lo : near; /* NaN in lo: keeps near */
            far = hi < far ? hi : far;
        }
        tn[c] = near;
        mask |= (near <= far * PAD) << c;
    }
    return mask;
#endif
}

bool ray__intersect2(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                     ray_hit *hit, ray_counters *cnt) {
    ray__hit_miss(hit);
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    box_ray br;
    box_setup(r, aux, &br);
    ray_hit best = {tmax, 0.0f, 0.0f, RAY_NO_HIT};
    uint64_t visits = 0, tests = 0;
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    for (;;) {
        if (count == RAY__INNER) {
            const ray__node *n = &rb->nodes[ref];
            float tn[4];
            ++visits;
            int mask = box2(&br, n, tmin, best.t, tn);
            if (mask == 3) {
                int first = tn[1] < tn[0];
                stack[sp].ref = n->ref[1 - first];
                stack[sp].count = n->count[1 - first];
                stack[sp].tnear = tn[1 - first];
                ++sp;
                ref = n->ref[first];
                count = n->count[first];
                continue;
            }
            if (mask != 0) {
                int c = mask >> 1;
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
            if (stack[sp].tnear <= best.t * PAD) {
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

bool ray__occluded2(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                    ray_counters *cnt) {
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    box_ray br;
    box_setup(r, aux, &br);
    const ray__tri_ray tr = aux->tr;
    uint64_t visits = 0, tests = 0;
    bool found = false;
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    for (;;) {
        if (count == RAY__INNER) {
            const ray__node *n = &rb->nodes[ref];
            float tn[4];
            ++visits;
            int mask = box2(&br, n, tmin, tmax, tn);
            if (mask == 3) {
                int first = tn[1] < tn[0];
                stack[sp].ref = n->ref[1 - first];
                stack[sp].count = n->count[1 - first];
                ++sp;
                ref = n->ref[first];
                count = n->count[first];
                continue;
            }
            if (mask != 0) {
                int c = mask >> 1;
                ref = n->ref[c];
                count = n->count[c];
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

bool ray__intersect_all(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray_hit *hit,
                        ray_counters *cnt) {
    ray__hit_miss(hit);
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    ray_hit best = {tmax, 0.0f, 0.0f, RAY_NO_HIT};
    ray__leaf_closest(aux, rb->tris, rb->n_tris, tmin, &best);
    if (cnt) {
        cnt->tri_tests += rb->n_tris;
    }
    if (best.prim_idx == RAY_NO_HIT) {
        return false;
    }
    *hit = best;
    return true;
}

bool ray__occluded_all(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray_counters *cnt) {
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    if (cnt) {
        cnt->tri_tests += rb->n_tris;
    }
    return ray__tri_any(&aux->tr, rb->tris, rb->n_tris, tmin, tmax);
}

static bool intersect_aux(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray_hit *hit,
                          ray_counters *cnt) {
    ray__entry local[RAY__STACK_LOCAL];
    if (rb->stack_need <= RAY__STACK_LOCAL) {
        return ray__intersect_stack(rb, r, aux, local, hit, cnt);
    }
    ray__entry *heap = malloc(sizeof *heap * rb->stack_need);
    if (!heap) {
        return ray__intersect_all(rb, r, aux, hit, cnt); /* same result, no memory needed */
    }
    bool h = ray__intersect_stack(rb, r, aux, heap, hit, cnt);
    free(heap);
    return h;
}

/* The kernels check the ray (ray__prepare) and write the miss record themselves. */
bool ray_bvh_intersect(const ray_bvh *rb, const ray *r, ray_hit *hit, ray_counters *cnt) {
    ray__aux aux;
    ray__aux_plain(r, &aux);
    return intersect_aux(rb, r, &aux, hit, cnt);
}

bool ray_bvh_intersect_precise(const ray_bvh *rb, const ray_precise *rp, ray_hit *hit,
                               ray_counters *cnt) {
    ray r;
    ray__aux aux;
    if (!ray__aux_precise(rp, &r, &aux)) {
        ray__hit_miss(hit);
        return false;
    }
    return intersect_aux(rb, &r, &aux, hit, cnt);
}

bool ray_bvh_intersect_with(const ray_bvh *rb, const ray_precise *rp, ray_tri_test test, void *ctx,
                            float slack, ray_hit *hit, ray_counters *cnt) {
    ray r;
    ray__aux aux;
    if (!ray__aux_precise(rp, &r, &aux) || !(slack >= 0.0f)) {
        ray__hit_miss(hit);
        return false;
    }
    aux.test = test;
    aux.test_ctx = ctx;
    for (int k = 0; k < 3; ++k) {
        /* Widened outwards, rounding included: org_lo up, org_hi down. */
        aux.org_lo[k] = nextafterf(aux.org_lo[k] + slack, INFINITY);
        aux.org_hi[k] = nextafterf(aux.org_hi[k] - slack, -INFINITY);
    }
    return intersect_aux(rb, &r, &aux, hit, cnt);
}

bool ray_bvh_occluded(const ray_bvh *rb, const ray *r, ray_counters *cnt) {
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    ray__aux aux;
    ray__aux_plain(r, &aux);
    ray__entry local[RAY__STACK_LOCAL];
    if (rb->stack_need <= RAY__STACK_LOCAL) {
        return ray__occluded_stack(rb, r, &aux, local, cnt);
    }
    ray__entry *heap = malloc(sizeof *heap * rb->stack_need);
    if (!heap) {
        return ray__occluded_all(rb, r, &aux, cnt);
    }
    bool h = ray__occluded_stack(rb, r, &aux, heap, cnt);
    free(heap);
    return h;
}
