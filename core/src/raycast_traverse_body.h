/* The traversal loops of the flattened BVH, one copy for every node width and
 * instruction set: the including file (raycast_traverse2.c, raycast_traverse4.c,
 * raycast_traverse8_<isa>.c) defines
 *   RAYW_NODE_T            the node type (ray__node, ray__node4, ray__node8),
 *   RAYW_NODE(rb, i)       node i of the ray_bvh,
 *   RAYW_BOX_RAY_T         one ray's box-test constants, with a float t_scale,
 *   RAYW_BOX_SETUP(r, aux, br) and RAYW_BOX(br, node, tmin, tmax, tn): the child boxes
 *                          of a node against one ray (bit c: child c entered, tn[c] its
 *                          entry distance, in t * t_scale),
 *   RAYW_INTERSECT, RAYW_OCCLUDED the names of the two kernels it defines,
 * then includes this file (once per translation unit).
 *
 * Closest hit visits the entered children nearest first and pops a pushed child only
 * while its entry distance is within the best hit (widened by RAY__PAD); any hit visits
 * them in slot order (raycast.c puts the larger area first at width 8) and stops at the
 * first hit. The result depends only on the ray and the triangles (tri_watertight.c:
 * smallest t, then lowest id), never on the order. */
#include "core/raycast.h"
#include "raycast_internal.h"

/* The triangle tests: the scalar ones unless the including file (built for AVX2) names
 * the four-lane ones of tri_watertight4.h. */
#if !defined(RAYW_TRI_CLOSEST)
#define RAYW_TRI_CLOSEST ray__tri_closest
#define RAYW_TRI_ANY     ray__tri_any
#endif

/* Lowest and highest set bit of a non-zero mask (GCC and Clang builtins). */
static inline int lowest_bit(unsigned mask) {
    return __builtin_ctz(mask);
}
static inline int highest_bit(unsigned mask) {
    return 31 - __builtin_clz(mask);
}

static inline void push_child(ray__entry *stack, size_t *sp, const RAYW_NODE_T *n, int c,
                              const float *tn) {
    stack[*sp].ref = n->ref[c];
    stack[*sp].count = n->count[c];
    stack[*sp].tnear = tn[c];
    ++*sp;
}

/* Pushes the children in mask (non-zero) except the nearest, farthest first so that the
 * next nearest is on top; returns the nearest. */
static inline int push_all_but_nearest(ray__entry *stack, size_t *sp, const RAYW_NODE_T *n,
                                       unsigned mask, const float *tn) {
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
        push_child(stack, sp, n, c1, tn);
        return c0;
    }
    int c[8] = {c0, c1};
    int k = 2;
    while (mask != 0) {
        c[k++] = lowest_bit(mask);
        mask &= mask - 1;
    }
    for (int i = 1; i < k; ++i) { /* insertion sort, farthest first */
        int x = c[i], j = i;
        while (j > 0 && tn[c[j - 1]] < tn[x]) {
            c[j] = c[j - 1];
            --j;
        }
        c[j] = x;
    }
    for (int i = 0; i + 1 < k; ++i) {
        push_child(stack, sp, n, c[i], tn);
    }
    return c[k - 1];
}

bool RAYW_INTERSECT(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                    ray_hit *hit, ray_counters *cnt) {
    ray__hit_miss(hit);
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    RAYW_BOX_RAY_T br;
    RAYW_BOX_SETUP(r, aux, &br);
    ray_hit best = {tmax, 0.0f, 0.0f, RAY_NO_HIT};
    uint64_t visits = 0, tests = 0;
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    for (;;) {
        if (count == RAY__INNER) {
            const RAYW_NODE_T *n = RAYW_NODE(rb, ref);
            float tn[8];
            ++visits;
            unsigned mask = RAYW_BOX(&br, n, tmin * br.t_scale, best.t * br.t_scale, tn);
            if (aux->keyed) {
                mask &= ray__key_mask(rb, ref, aux);
            }
            if (mask != 0) {
                int c = push_all_but_nearest(stack, &sp, n, mask, tn);
                ref = n->ref[c];
                count = n->count[c];
                continue;
            }
        } else if (count > 0) {
            tests += count;
            ray__leaf_closest_at(rb, aux, ref, count, tmin, &best, RAYW_TRI_CLOSEST);
        }
        for (;;) { /* pop the next child still nearer than the best hit */
            if (sp == 0) {
                goto done;
            }
            --sp;
            if (stack[sp].tnear <= best.t * br.t_scale * RAY__PAD) {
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

bool RAYW_OCCLUDED(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                   ray_counters *cnt) {
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    RAYW_BOX_RAY_T br;
    RAYW_BOX_SETUP(r, aux, &br);
    const ray__tri_ray tr = aux->tr;
    uint64_t visits = 0, tests = 0;
    bool found = false;
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    for (;;) {
        if (count == RAY__INNER) {
            const RAYW_NODE_T *n = RAYW_NODE(rb, ref);
            float tn[8];
            ++visits;
            unsigned mask = RAYW_BOX(&br, n, tmin * br.t_scale, tmax * br.t_scale, tn);
            if (mask != 0) { /* enter the first, push the others, last slot deepest */
                int c0 = lowest_bit(mask);
                mask &= mask - 1;
                while (mask != 0) {
                    int c = highest_bit(mask);
                    push_child(stack, &sp, n, c, tn);
                    mask &= ~(1u << c);
                }
                ref = n->ref[c0];
                count = n->count[c0];
                continue;
            }
        } else if (count > 0) {
            tests += count;
            if (RAYW_TRI_ANY(&tr, rb->tris + ref, count, tmin, tmax)) {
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
