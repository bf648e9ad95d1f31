/* Packet traversal of raycast_packet.h, private to core, in two parts.
 *
 * 1. Declarations (always): the packet's per-ray state, the stack entry, and the kernels
 *    of each instruction set, which raycast_packet.c dispatches between.
 * 2. The kernels' traversal loops (only where RAY__PKT_ISA is defined): an instruction
 *    set's file (raycast_packet_<isa>.c) defines its box tests and lane helpers, then
 *    RAY__PKT_LANES and RAY__PKT_ISA, then includes this header, which defines
 *    ray__pkt_intersect_<isa> and ray__pkt_occluded_<isa> from them (the scheme of
 *    raycast_traverse8_body.h; the loops live here to keep the packet code in the files
 *    named raycast_packet*).
 *
 * Design. Lane l of a packet is ray l; each ray keeps its own window, its own best hit
 * and its own box-test constants. An inner node is tested in one of two ways, both the
 * single-ray slab test of raycast_traverse8_<isa>.c / raycast_traverse4.c operation for
 * operation, so that every ray enters exactly the boxes its own test enters:
 * - ray lanes (lanes_mode; AVX2, when all live rays have the same direction signs, as the rays of a
 *   tile row and their shadow rays towards one light do): the rays meet the same planes
 *   first, so each non-empty child's box is broadcast and tested against the eight rays
 *   at once; eight vector tests per 8-wide node, whatever the number of active rays;
 * - child lanes (otherwise, and in the SSE2 kernels): each active ray tests all the
 *   children at once (box8 / box4), one test per active ray, never more than the rays
 *   alone would do; the 8x8 bit matrix "ray l enters child c" is transposed to give each
 *   child its rays.
 * Either way the packet fetches, orders and pushes each node once for all its rays. The
 * children some active ray enters are visited nearest first by the entry distances of
 * the lowest active ray (the single-ray order for that ray), the others pushed with
 * their rays and every ray's entry distance. A pop keeps only the rays whose entry
 * distance is within their own best t * RAY__PAD (the single-ray cull) and skips the
 * entry when none is left. A leaf runs the single-ray triangle test (ray__leaf_closest /
 * ray__tri_any) for each of its rays, with that ray's window and best hit. So every ray
 * tests every box and triangle its single-ray traversal needs, with the same arithmetic
 * (in other orders and with some more), and the order-independent closest-hit rule of
 * tri_watertight.c (smallest t, then lowest id) gives the same bits. Rays whose box
 * tests need a scaled direction go to the single-ray kernel (ray__pkt_take_solo).
 *
 * The stack: an entry is pushed for a child of a node on the current root path, at most
 * width - 1 per node, so rb->stack_need entries suffice, as for one ray. */
#ifndef CORE_RAYCAST_PACKET_INTERNAL_H
#define CORE_RAYCAST_PACKET_INTERNAL_H

#include "core/raycast_packet.h"
#include "raycast_internal.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#define RAY__PKT RAY_PACKET_SIZE

/* A packet's rays, ready for the kernels. Only the lanes in `live` are read. */
typedef struct ray__pkt {
    uint32_t n;    /* rays, 1..RAY__PKT */
    unsigned live; /* bit l: ray l passed ray__prepare (and the query is valid) */
    ray r[RAY__PKT];
    ray__aux aux[RAY__PKT]; /* a shared query: keyed and key range equal in every lane */
    float tmin[RAY__PKT], tmax[RAY__PKT]; /* the windows after ray__prepare */
} ray__pkt;

/* A pushed child: its reference, the lanes that entered it, and (closest hit) each
 * lane's entry distance. */
typedef struct ray__pkt_entry {
    float tnear[RAY__PKT];
    uint32_t ref;
    uint32_t count;
    uint32_t lanes;
    uint32_t pad_;
} ray__pkt_entry;

/* For rb->width 4 and 8. stack has rb->stack_need entries. The closest hit writes
 * best[0..p->n) (a miss record for a lane that misses or is not live); the any hit sets
 * occluded[l] to 1 or 0 for l < p->n. */
#define RAY__DECLARE_PKT_KERNELS(isa)                                                          \
    void ray__pkt_intersect_##isa(const ray_bvh *rb, const ray__pkt *p, ray__pkt_entry *stack, \
                                  ray_hit *best, ray_counters *cnt);                           \
    void ray__pkt_occluded_##isa(const ray_bvh *rb, const ray__pkt *p, ray__pkt_entry *stack,  \
                                 uint8_t *occluded, ray_counters *cnt);
RAY__DECLARE_PKT_KERNELS(sse2)
RAY__DECLARE_PKT_KERNELS(avx2)

/* The kernel for rb (AVX2 when rb->isa allows it), widths 4 and 8. */
static inline void ray__pkt_intersect(const ray_bvh *rb, const ray__pkt *p,
                                      ray__pkt_entry *stack, ray_hit *best, ray_counters *cnt) {
    if (rb->isa >= RAY__ISA_AVX2) {
        ray__pkt_intersect_avx2(rb, p, stack, best, cnt);
    } else {
        ray__pkt_intersect_sse2(rb, p, stack, best, cnt);
    }
}

static inline void ray__pkt_occluded(const ray_bvh *rb, const ray__pkt *p,
                                     ray__pkt_entry *stack, uint8_t *occluded,
                                     ray_counters *cnt) {
    if (rb->isa >= RAY__ISA_AVX2) {
        ray__pkt_occluded_avx2(rb, p, stack, occluded, cnt);
    } else {
        ray__pkt_occluded_sse2(rb, p, stack, occluded, cnt);
    }
}

/* Lane l of p from a float ray, as ray_bvh_intersect and ray_bvh_occluded set it up. */
static inline void ray__pkt_lane_plain(ray__pkt *p, uint32_t l, const ray *r) {
    p->r[l] = *r;
    ray__aux_plain(r, &p->aux[l]);
    if (ray__prepare(r, &p->tmin[l], &p->tmax[l])) {
        p->live |= 1u << l;
    }
}

/* The live lanes a packet leaves to the single-ray kernel (taken out of p->live): those
 * whose box tests need a direction scale (ray__box_dir_scale: a component 0 < |d| <
 * 2^-126, whose reciprocal may overflow). The packet's box tests take the direction as
 * it is; such rays are rare enough to go one by one. */
static inline unsigned ray__pkt_take_solo(ray__pkt *p) {
    unsigned solo = 0;
    for (uint32_t l = 0; l < p->n; ++l) {
        float t_scale;
        if ((p->live >> l & 1u) && ray__box_dir_scale(p->r[l].dir, &t_scale) != 1.0f) {
            solo |= 1u << l;
            p->live &= ~(1u << l);
        }
    }
    return solo;
}

#endif

/* ---- part 2: the traversal loops, for the instruction set RAY__PKT_ISA ---------------- */
#if defined(RAY__PKT_ISA) && !defined(RAY__PKT_BODY_DEFINED)
#define RAY__PKT_BODY_DEFINED

/* The including file includes raycast_box.h (one ray's tests of a node, ray__box8 and
 * ray__box4, for its instruction set) and defines pkt_le8(a, b): bit l set when
 * a[l] <= b[l]; pkt_column8(tn, c, out):
 * out[l] = tn[l][c] (tn is not const: C11 cannot pass a 2D array to a const one).
 *
 * With RAY__PKT_LANES 1 it also defines the ray-lane test for packets whose rays share
 * their direction signs: pkt_lanes (the rays' constants, one ray per SIMD lane),
 * pkt_lanes_setup(p, pl) and pkt_lanes_node(pl, node, width, bt, act, tn, lanes): for each
 * non-empty child c, the single-ray slab test of all eight rays at once (window
 * [tmin, bt]), lanes[c] the active rays that enter it and tn[c][l] their entry
 * distances; returns the mask of children some active ray enters. */

#define RAY__PKT_CAT2(a, b) a##b
#define RAY__PKT_CAT(a, b)  RAY__PKT_CAT2(a, b)
#define RAY__PKT_NAME(f)    RAY__PKT_CAT(f, RAY__PKT_ISA)

/* Forces the generic loops to be specialized for each width and test mode. */
#define RAY__PKT_INLINE static inline __attribute__((always_inline))

/* The triangle tests: the scalar ones unless the including file (built for AVX2) names
 * the four-lane ones of tri_watertight4.h. */
#if !defined(RAY__PKT_TRI_CLOSEST)
#define RAY__PKT_TRI_CLOSEST ray__tri_closest
#define RAY__PKT_TRI_ANY     ray__tri_any
#endif

typedef ray__box_ray pkt_box_ray;

static inline int pkt_lowest(unsigned mask) {
    return __builtin_ctz(mask);
}
static inline int pkt_highest(unsigned mask) {
    return 31 - __builtin_clz(mask);
}

/* Transposes the 8x8 bit matrix whose row i is byte i of x (Hacker's Delight, 7-3):
 * from "byte l: the children ray l enters" to "byte c: the rays that enter child c". */
static inline uint64_t pkt_transpose8(uint64_t x) {
    uint64_t t = (x ^ (x >> 7)) & 0x00AA00AA00AA00AAull;
    x ^= t ^ (t << 7);
    t = (x ^ (x >> 14)) & 0x0000CCCC0000CCCCull;
    x ^= t ^ (t << 14);
    t = (x ^ (x >> 28)) & 0x00000000F0F0F0F0ull;
    x ^= t ^ (t << 28);
    return x;
}

/* Whether all live rays have the same direction signs (the sign bit, so -0 differs from
 * +0, as it does for the slab test's choice of planes). */
static inline bool pkt_signs_uniform(const ray__pkt *p) {
    unsigned all = 0, any = 0;
    bool first = true;
    for (unsigned a = p->live; a != 0; a &= a - 1) {
        const float *d = p->r[pkt_lowest(a)].dir;
        unsigned s = (signbit(d[0]) ? 1u : 0u) | (signbit(d[1]) ? 2u : 0u) |
                     (signbit(d[2]) ? 4u : 0u);
        all = first ? s : all & s;
        any |= s;
        first = false;
    }
    return all == any;
}

/* The state of a node test, for ordering and pushing the children. Child lanes (one
 * test per ray): tn[lane][child], and a push gathers a column, rows of inactive rays
 * included, so those are zeroed at the start and later keep older values, which the
 * lane masks ignore. Ray lanes: tn[child][lane], read only for the children tested. */
typedef struct pkt_node_out {
    float tn[8][8];
    unsigned lanes[8]; /* per child entered: the active rays that enter it */
} pkt_node_out;

/* t_scale is 1 for every ray a packet keeps (ray__pkt_take_solo). */
RAY__PKT_INLINE void pkt_box_setup(const ray *r, const ray__aux *aux, uint32_t w,
                                   pkt_box_ray *br) {
    (void)w;
    ray__box_setup(r, aux, br);
}

/* The child references of a node: ref[c], and count[c] in *count. */
RAY__PKT_INLINE const uint32_t *pkt_children(const ray_bvh *rb, uint32_t w, uint32_t node,
                                             const uint32_t **count) {
    if (w == 8) {
        *count = rb->nodes8[node].count;
        return rb->nodes8[node].ref;
    }
    *count = rb->nodes4[node].count;
    return rb->nodes4[node].ref;
}

/* The children of node some ray of act enters (window [tmin, far[l]] per ray), each with
 * its rays in o->lanes, by one test per ray (child lanes) or per child (ray lanes). */
RAY__PKT_INLINE unsigned pkt_node(const ray_bvh *rb, uint32_t w, uint32_t node, unsigned act,
                                  const ray__pkt *p, const pkt_box_ray *br, const void *pl,
                                  const float *far, pkt_node_out *o, const bool lanes_mode) {
#if RAY__PKT_LANES
    if (lanes_mode) {
        const void *n = w == 8 ? (const void *)&rb->nodes8[node] : (const void *)&rb->nodes4[node];
        return pkt_lanes_node(pl, n, w, far, act, o->tn, o->lanes);
    }
#else
    (void)pl;
    (void)lanes_mode;
#endif
    uint64_t rows = 0;
    unsigned any = 0;
    for (unsigned a = act; a != 0; a &= a - 1) {
        int l = pkt_lowest(a);
        unsigned m = w == 8 ? ray__box8(&br[l], &rb->nodes8[node], p->tmin[l], far[l], o->tn[l])
                            : ray__box4(&br[l], &rb->nodes4[node], p->tmin[l], far[l], o->tn[l]);
        rows |= (uint64_t)m << (8 * l);
        any |= m;
    }
    uint64_t cols = pkt_transpose8(rows);
    for (unsigned a = any; a != 0; a &= a - 1) {
        int c = pkt_lowest(a);
        o->lanes[c] = (unsigned)(cols >> (8 * c)) & 0xffu;
    }
    return any;
}

static inline float pkt_key(pkt_node_out *o, int c, int lead, bool lanes_mode) {
    return lanes_mode ? o->tn[c][lead] : o->tn[lead][c];
}

static inline void pkt_push(ray__pkt_entry *stack, size_t *sp, const uint32_t *ref,
                            const uint32_t *count, int c, const pkt_node_out *o) {
    ray__pkt_entry *e = &stack[(*sp)++];
    e->ref = ref[c];
    e->count = count[c];
    e->lanes = o->lanes[c];
}

/* pkt_push with each lane's entry distance. */
RAY__PKT_INLINE void pkt_push_near(ray__pkt_entry *stack, size_t *sp, const uint32_t *ref,
                                   const uint32_t *count, int c, pkt_node_out *o,
                                   const bool lanes_mode) {
    if (lanes_mode) {
        memcpy(stack[*sp].tnear, o->tn[c], sizeof stack[*sp].tnear);
    } else {
        pkt_column8(o->tn, c, stack[*sp].tnear);
    }
    pkt_push(stack, sp, ref, count, c, o);
}

/* Pushes the children in mask (non-zero) except the nearest for ray `lead`, farthest
 * first (the single-ray kernels' order for that ray); returns the nearest. */
RAY__PKT_INLINE int pkt_push_but_nearest(ray__pkt_entry *stack, size_t *sp, const uint32_t *ref,
                                         const uint32_t *count, unsigned mask, int lead,
                                         pkt_node_out *o, const bool lanes_mode) {
    int c0 = pkt_lowest(mask);
    mask &= mask - 1;
    if (mask == 0) {
        return c0;
    }
    int c1 = pkt_lowest(mask);
    mask &= mask - 1;
    if (mask == 0) { /* two: the common case */
        if (pkt_key(o, c1, lead, lanes_mode) < pkt_key(o, c0, lead, lanes_mode)) {
            int c = c0;
            c0 = c1;
            c1 = c;
        }
        pkt_push_near(stack, sp, ref, count, c1, o, lanes_mode);
        return c0;
    }
    int c[8] = {c0, c1};
    float key[8];
    key[0] = pkt_key(o, c0, lead, lanes_mode);
    key[1] = pkt_key(o, c1, lead, lanes_mode);
    int k = 2;
    while (mask != 0) {
        c[k] = pkt_lowest(mask);
        key[k] = pkt_key(o, c[k], lead, lanes_mode);
        ++k;
        mask &= mask - 1;
    }
    for (int i = 1; i < k; ++i) { /* insertion sort, farthest first */
        int x = c[i], j = i;
        float kx = key[i];
        while (j > 0 && key[j - 1] < kx) {
            c[j] = c[j - 1];
            key[j] = key[j - 1];
            --j;
        }
        c[j] = x;
        key[j] = kx;
    }
    for (int i = 0; i + 1 < k; ++i) {
        pkt_push_near(stack, sp, ref, count, c[i], o, lanes_mode);
    }
    return c[k - 1];
}

/* An inner node of the closest hit: pushes the children to visit later and returns the
 * one to enter now (its rays in o->lanes), or -1 when no active ray enters any. */
RAY__PKT_INLINE int pkt_step_closest(const ray_bvh *rb, uint32_t w, uint32_t node, unsigned act,
                                     const ray__pkt *p, const pkt_box_ray *br, const void *pl,
                                     const float *bt, bool keyed, ray__pkt_entry *stack,
                                     size_t *sp, pkt_node_out *o, const bool lanes_mode) {
    unsigned any = pkt_node(rb, w, node, act, p, br, pl, bt, o, lanes_mode);
    int lead = pkt_lowest(act);
    if (keyed) {
        any &= ray__key_mask(rb, node, &p->aux[lead]);
    }
    if (any == 0) {
        return -1;
    }
    const uint32_t *counts;
    const uint32_t *refs = pkt_children(rb, w, node, &counts);
    return pkt_push_but_nearest(stack, sp, refs, counts, any, lead, o, lanes_mode);
}

RAY__PKT_INLINE void pkt_intersect_w(const ray_bvh *rb, const ray__pkt *p, ray__pkt_entry *stack,
                                     ray_hit *best, ray_counters *cnt, const uint32_t w,
                                     const bool lanes_mode) {
    pkt_box_ray br[RAY__PKT];
#if RAY__PKT_LANES
    pkt_lanes pl;
    if (lanes_mode) {
        pkt_lanes_setup(p, &pl);
    }
    const void *plp = &pl;
#else
    const void *plp = NULL;
#endif
    /* Per lane: the best t, and the bound a pushed child's entry must meet. */
    float bt[RAY__PKT] = {0}, bt_pad[RAY__PKT] = {0};
    pkt_node_out o;
    if (!lanes_mode) { /* see pkt_node_out */
        memset(&o, 0, sizeof o);
    }
    for (uint32_t l = 0; l < p->n; ++l) {
        best[l] = (ray_hit){(float)INFINITY, 0.0f, 0.0f, RAY_NO_HIT};
    }
    for (unsigned a = p->live; a != 0; a &= a - 1) {
        int l = pkt_lowest(a);
        if (!lanes_mode) {
            pkt_box_setup(&p->r[l], &p->aux[l], w, &br[l]);
        }
        best[l].t = bt[l] = p->tmax[l];
        bt_pad[l] = bt[l] * RAY__PAD;
    }
    uint64_t visits = 0, tests = 0;
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    unsigned act = p->live;
    if (act == 0) {
        goto done;
    }
    const bool keyed = p->aux[pkt_lowest(act)].keyed;
    for (;;) {
        if (count == RAY__INNER) {
            visits += (uint64_t)__builtin_popcount(act); /* ray-node visits */
            int c = pkt_step_closest(rb, w, ref, act, p, br, plp, bt, keyed, stack, &sp, &o,
                                     lanes_mode);
            if (c >= 0) {
                const uint32_t *counts;
                const uint32_t *refs = pkt_children(rb, w, ref, &counts);
                ref = refs[c];
                count = counts[c];
                act = o.lanes[c];
                continue;
            }
        } else if (count > 0) {
            for (unsigned a = act; a != 0; a &= a - 1) {
                int l = pkt_lowest(a);
                tests += count;
                ray__leaf_closest_at(rb, &p->aux[l], ref, count, p->tmin[l], &best[l],
                                     RAY__PKT_TRI_CLOSEST);
                bt[l] = best[l].t;
                bt_pad[l] = bt[l] * RAY__PAD;
            }
        }
        for (;;) { /* pop the next child with a lane still nearer than its best hit */
            if (sp == 0) {
                goto done;
            }
            --sp;
            act = stack[sp].lanes & pkt_le8(stack[sp].tnear, bt_pad);
            if (act != 0) {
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
    for (uint32_t l = 0; l < p->n; ++l) {
        if (best[l].prim_idx == RAY_NO_HIT) {
            ray__hit_miss(&best[l]);
        }
    }
}

RAY__PKT_INLINE void pkt_occluded_w(const ray_bvh *rb, const ray__pkt *p, ray__pkt_entry *stack,
                                    uint8_t *occluded, ray_counters *cnt, const uint32_t w,
                                    const bool lanes_mode) {
    pkt_box_ray br[RAY__PKT];
#if RAY__PKT_LANES
    pkt_lanes pl;
    if (lanes_mode) {
        pkt_lanes_setup(p, &pl);
    }
    const void *plp = &pl;
#else
    const void *plp = NULL;
#endif
    pkt_node_out o; /* entry distances unused: slot order */
    for (uint32_t l = 0; l < p->n; ++l) {
        occluded[l] = 0;
    }
    for (unsigned a = p->live; a != 0 && !lanes_mode; a &= a - 1) {
        int l = pkt_lowest(a);
        pkt_box_setup(&p->r[l], &p->aux[l], w, &br[l]);
    }
    uint64_t visits = 0, tests = 0;
    unsigned alive = p->live; /* lanes without a hit yet */
    size_t sp = 0;
    uint32_t ref = 0, count = RAY__INNER;
    unsigned act = alive;
    if (act == 0) {
        goto done;
    }
    for (;;) {
        if (count == RAY__INNER) {
            visits += (uint64_t)__builtin_popcount(act); /* ray-node visits */
            unsigned any = pkt_node(rb, w, ref, act, p, br, plp, p->tmax, &o, lanes_mode);
            if (any != 0) { /* enter the first, push the others, the last slot deepest */
                const uint32_t *counts;
                const uint32_t *refs = pkt_children(rb, w, ref, &counts);
                int c0 = pkt_lowest(any);
                any &= any - 1;
                while (any != 0) {
                    int c = pkt_highest(any);
                    pkt_push(stack, &sp, refs, counts, c, &o);
                    any &= ~(1u << c);
                }
                ref = refs[c0];
                count = counts[c0];
                act = o.lanes[c0];
                continue;
            }
        } else if (count > 0) {
            for (unsigned a = act; a != 0; a &= a - 1) {
                int l = pkt_lowest(a);
                tests += count;
                if (RAY__PKT_TRI_ANY(&p->aux[l].tr, rb->tris + ref, count, p->tmin[l],
                                 p->tmax[l])) {
                    occluded[l] = 1;
                    alive &= ~(1u << l);
                }
            }
            if (alive == 0) {
                break;
            }
        }
        for (;;) { /* pop the next child with a lane still looking */
            if (sp == 0) {
                goto done;
            }
            --sp;
            act = stack[sp].lanes & alive;
            if (act != 0) {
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
}

/* The ray-lane test where the instruction set has it and the rays' signs allow it. */
static inline bool pkt_use_lanes(const ray__pkt *p) {
    return RAY__PKT_LANES && p->live != 0 && pkt_signs_uniform(p);
}

void RAY__PKT_NAME(ray__pkt_intersect_)(const ray_bvh *rb, const ray__pkt *p,
                                        ray__pkt_entry *stack, ray_hit *best,
                                        ray_counters *cnt) {
    bool lanes = pkt_use_lanes(p);
    if (rb->width == 8) {
        if (lanes) {
            pkt_intersect_w(rb, p, stack, best, cnt, 8, true);
        } else {
            pkt_intersect_w(rb, p, stack, best, cnt, 8, false);
        }
    } else if (lanes) {
        pkt_intersect_w(rb, p, stack, best, cnt, 4, true);
    } else {
        pkt_intersect_w(rb, p, stack, best, cnt, 4, false);
    }
}

void RAY__PKT_NAME(ray__pkt_occluded_)(const ray_bvh *rb, const ray__pkt *p,
                                       ray__pkt_entry *stack, uint8_t *occluded,
                                       ray_counters *cnt) {
    bool lanes = pkt_use_lanes(p);
    if (rb->width == 8) {
        if (lanes) {
            pkt_occluded_w(rb, p, stack, occluded, cnt, 8, true);
        } else {
            pkt_occluded_w(rb, p, stack, occluded, cnt, 8, false);
        }
    } else if (lanes) {
        pkt_occluded_w(rb, p, stack, occluded, cnt, 4, true);
    } else {
        pkt_occluded_w(rb, p, stack, occluded, cnt, 4, false);
    }
}

#endif
