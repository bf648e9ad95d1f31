/* The single-ray entry points (stack choice, brute-force fallback) and ray checks. The
 * kernels are raycast_traverse_body.h's loops over the box tests of raycast_traverse2.c,
 * raycast_traverse4.c and raycast_traverse8_<isa>.c.
 *
 * Slab test, per axis k and child c: the entry and exit distances are
 * (near plane - org) * inv and (far plane - org) * inv, where the near plane is the min
 * for a positive direction and the max for a negative one (chosen by the sign bit of
 * inv = 1/dir, so -0 counts as negative and 1/-0 = -inf). They are folded into the
 * window as near = max(t, near) and far = min(t, far) with the new value first: a NaN
 * (0 * inf, from a ray lying in the slab's plane) leaves the running value, which makes
 * such a slab count as "the whole line". A box is entered when near <= far * RAY__PAD, RAY__PAD =
 * 1 + 4 gamma_3 (Ize, "Robust BVH Ray Traversal", JCGT 2013): three rounded operations
 * per distance cannot make the test miss a box the exact ray meets, nor lose a triangle
 * whose rounded t ties with the best one. */
#include "core/raycast.h"
#include "raycast_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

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

bool ray__leaf_closest(const ray__aux *aux, const ray__tri *tris, const uint32_t *keys,
                       uint32_t n, float tmin, ray_hit *best) {
    if (keys != NULL) {
        bool changed = false;
        for (uint32_t i = 0; i < n; ++i) {
            if (keys[i] >= aux->key_lo && keys[i] <= aux->key_hi) {
                changed |= ray__leaf_closest(aux, tris + i, NULL, 1, tmin, best);
            }
        }
        return changed;
    }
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
    aux->keyed = false;
    aux->key_lo = 0;
    aux->key_hi = 0;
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

bool ray__intersect_all(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray_hit *hit,
                        ray_counters *cnt) {
    ray__hit_miss(hit);
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    ray_hit best = {tmax, 0.0f, 0.0f, RAY_NO_HIT};
    (void)ray__leaf_closest(aux, rb->tris, aux->keyed ? rb->slot_key : NULL, rb->n_tris, tmin,
                            &best);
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

void ray_query_defaults(ray_query *q) {
    *q = (ray_query){.test = NULL, .test_ctx = NULL, .slack = 0.0f, .keyed = false};
}

bool ray_bvh_intersect_query(const ray_bvh *rb, const ray_precise *rp, const ray_query *q,
                             ray_hit *hit, ray_counters *cnt) {
    ray_query def;
    if (q == NULL) {
        ray_query_defaults(&def);
        q = &def;
    }
    ray r;
    ray__aux aux;
    if (!ray__aux_precise(rp, &r, &aux) || !(q->slack >= 0.0f) ||
        (q->keyed && rb->slot_key == NULL)) {
        ray__hit_miss(hit);
        return false;
    }
    aux.test = q->test;
    aux.test_ctx = q->test_ctx;
    aux.keyed = q->keyed;
    aux.key_lo = q->key_lo;
    aux.key_hi = q->key_hi;
    if (q->test != NULL || q->slack > 0.0f) {
        for (int k = 0; k < 3; ++k) {
            /* Widened outwards, rounding included: org_lo up, org_hi down. */
            aux.org_lo[k] = nextafterf(aux.org_lo[k] + q->slack, INFINITY);
            aux.org_hi[k] = nextafterf(aux.org_hi[k] - q->slack, -INFINITY);
        }
    }
    return intersect_aux(rb, &r, &aux, hit, cnt);
}

bool ray_bvh_intersect_with(const ray_bvh *rb, const ray_precise *rp, ray_tri_test test, void *ctx,
                            float slack, ray_hit *hit, ray_counters *cnt) {
    ray_query q;
    ray_query_defaults(&q);
    q.test = test;
    q.test_ctx = ctx;
    q.slack = slack;
    return ray_bvh_intersect_query(rb, rp, &q, hit, cnt);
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
