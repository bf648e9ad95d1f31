/* Choosing the batch of inefficient nodes for the insertion optimizer. */
#include "optimize_endpoints_internal.h"
#include "optimize_internal.h"

#include <stdlib.h>
#include <string.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* Relative floor of the divisions in the combined measure. Zero-area children are
 * common (flat and degenerate geometry); an absolute floor lets them dominate every
 * batch while nothing can move, a floor relative to the node does not. */
#define MEASURE_FLOOR_REL 1e-3

/* The combined measure from the areas of a node (an) and of its children (al, ar). */
static inline double measure_combined_areas(double an, double al, double ar) {
    if (!(an > 0.0)) {
        return 0.0;
    }
    double floor = MEASURE_FLOOR_REL * an;
    double mean = 0.5 * (al + ar), lo = al < ar ? al : ar;
    double m_sum = an / (mean > floor ? mean : floor);
    double m_min = an / (lo > floor ? lo : floor);
    return m_sum * m_min * an;
}

/* The combined measure of inner node n, whose area (m' with ep) an the caller has. */
static inline double measure_combined_with(const bvh_tree *tree, const bvh_node *n, double an,
                                           const bvh__ep_grid *ep) {
    if (!(an > 0.0)) {
        return 0.0;
    }
    return measure_combined_areas(an, bvh__objective_measure(ep, &tree->nodes[n->child[0]].box),
                                  bvh__objective_measure(ep, &tree->nodes[n->child[1]].box));
}

double bvh__measure_combined(const bvh_tree *tree, uint32_t n_idx) {
    const bvh_node *n = &tree->nodes[n_idx];
    return measure_combined_with(tree, n, bvh__node_area(n), NULL);
}

static bool is_candidate(const bvh_tree *tree, uint32_t id) {
    const bvh_node *n = &tree->nodes[id];
    return !bvh__is_leaf(n) && n->parent != BVH_NONE &&
           tree->nodes[n->parent].parent != BVH_NONE;
}

/* Larger measure first; node id breaks ties so the order is deterministic. */
static bool ranks_before(const double *m, const uint32_t *c, uint32_t a, uint32_t b) {
    return m[a] > m[b] || (m[a] == m[b] && c[a] < c[b]);
}

static void swap_slots(double *m, uint32_t *c, uint32_t a, uint32_t b) {
    double tm = m[a];
    m[a] = m[b];
    m[b] = tm;
    uint32_t tc = c[a];
    c[a] = c[b];
    c[b] = tc;
}

/* Quickselect: afterwards slots [0, k) hold the k best-ranked candidates. */
static void select_top(double *m, uint32_t *c, uint32_t n, uint32_t k) {
    uint32_t lo = 0, hi = n - 1;
    while (hi > lo) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (ranks_before(m, c, mid, lo)) {
            swap_slots(m, c, mid, lo);
        }
        if (ranks_before(m, c, hi, lo)) {
            swap_slots(m, c, hi, lo);
        }
        if (ranks_before(m, c, hi, mid)) {
            swap_slots(m, c, hi, mid);
        }
        double pm = m[mid];
        uint32_t pc = c[mid];
        uint32_t i = lo, j = hi;
        for (;;) {
            while (m[i] > pm || (m[i] == pm && c[i] < pc)) {
                ++i;
            }
            while (pm > m[j] || (pm == m[j] && pc < c[j])) {
                --j;
            }
            if (i >= j) {
                break;
            }
            swap_slots(m, c, i, j);
            ++i;
            --j;
        }
        if (k - 1 <= j) {
            hi = j;
        } else {
            lo = j + 1;
        }
    }
}

/* Insertion-sorts the first k slots by rank (k is a batch, a few thousand at most;
 * a heap sort would also do, but batches are processed best first). */
static void sort_top(double *m, uint32_t *c, uint32_t k) {
    /* Shell sort with Ciura-like gaps: no recursion, no allocation. */
    static const uint32_t gaps[] = {1750, 701, 301, 132, 57, 23, 10, 4, 1};
    for (size_t g = 0; g < sizeof gaps / sizeof gaps[0]; ++g) {
        uint32_t gap = gaps[g];
        for (uint32_t i = gap; i < k; ++i) {
            double tm = m[i];
            uint32_t tc = c[i];
            uint32_t j = i;
            while (j >= gap && (tm > m[j - gap] || (tm == m[j - gap] && tc < c[j - gap]))) {
                m[j] = m[j - gap];
                c[j] = c[j - gap];
                j -= gap;
            }
            m[j] = tm;
            c[j] = tc;
        }
    }
}

static double measure_of(const bvh_tree *tree, const bvh__selector *sel, bvh_select_measure m,
                         uint32_t id) {
    if (!is_candidate(tree, id)) {
        return -1.0;
    }
    /* One area serves the settled test and the measure. */
    const bvh_node *n = &tree->nodes[id];
    double an = bvh__objective_measure(sel->ep, &n->box);
    if (sel->settled && sel->settled[id] == an) {
        return -1.0;
    }
    return m == BVH_SELECT_AREA ? an : measure_combined_with(tree, n, an, sel->ep);
}

/* Lists the nodes whose kept measure is at least floor (>= 0) as candidates; returns
 * their number. */
static uint32_t list_at_least(const double *nm, uint32_t n_nodes, double floor,
                              bvh__selector *sel) {
    uint32_t n_cand = 0;
    uint32_t id = 0;
#if defined(__SSE2__)
    /* Most nodes fall below the floor: test four at a time (>= is false for NaN, as
     * in the scalar test), and look at each only when one of them passes. */
    const __m128d f = _mm_set1_pd(floor);
    for (; id + 4 <= n_nodes; id += 4) {
        int hit = _mm_movemask_pd(_mm_cmpge_pd(_mm_loadu_pd(nm + id), f)) |
                  _mm_movemask_pd(_mm_cmpge_pd(_mm_loadu_pd(nm + id + 2), f)) << 2;
        for (uint32_t j = 0; hit; ++j, hit >>= 1) {
            if (hit & 1) {
                sel->cand[n_cand] = id + j;
                sel->measure[n_cand++] = nm[id + j];
            }
        }
    }
#endif
    for (; id < n_nodes; ++id) {
        if (nm[id] >= floor) {
            sel->cand[n_cand] = id;
            sel->measure[n_cand++] = nm[id];
        }
    }
    return n_cand;
}

/* Empties the kept list of nodes at or above the floor and marks it out of date. */
static void above_clear(bvh__selector *sel) {
    if (!sel->above) {
        return;
    }
    for (uint32_t i = 0; i < sel->n_above; ++i) {
        sel->in_above[sel->above[i]] = 0;
    }
    sel->n_above = 0;
    sel->above_valid = false;
}

/* Makes the kept list the n_cand nodes just listed by list_at_least. */
static void above_build(bvh__selector *sel, uint32_t n_cand) {
    for (uint32_t i = 0; i < n_cand; ++i) {
        sel->above[i] = sel->cand[i];
        sel->in_above[sel->cand[i]] = 1;
    }
    sel->n_above = n_cand;
    sel->above_valid = true;
}

/* list_at_least from the kept list: drops the nodes that fell below the floor and
 * lists the rest as candidates; returns their number. */
static uint32_t list_above(const double *nm, double floor, bvh__selector *sel) {
    uint32_t w = 0;
    for (uint32_t i = 0; i < sel->n_above; ++i) {
        uint32_t id = sel->above[i];
        if (nm[id] >= floor) {
            sel->above[w] = id;
            sel->cand[w] = id;
            sel->measure[w++] = nm[id];
        } else {
            sel->in_above[id] = 0;
        }
    }
    sel->n_above = w;
    return w;
}

/* How many batches' worth of nodes the next listing aims to keep above its floor: a
 * batch changes the measures of its k nodes and of their neighbours, so a few k keep
 * the floor good for several batches. */
#define LIST_FLOOR_BATCHES 16u

/* The floor for the next batch, after select_top put the k best of the n_cand listed
 * (all at or above floor) in front: the measure of rank LIST_FLOOR_BATCHES * k when
 * that many were listed, else the same floor while it still lists 2k, else 0 (list
 * all, then choose afresh). */
static double next_list_floor(bvh__selector *sel, uint32_t n_cand, uint32_t k, double floor) {
    uint64_t want = (uint64_t)LIST_FLOOR_BATCHES * k;
    if ((uint64_t)n_cand > want) {
        uint32_t rest = (uint32_t)want - k;
        select_top(sel->measure + k, sel->cand + k, n_cand - k, rest);
        double f = sel->measure[k];
        for (uint32_t i = k + 1; i < k + rest; ++i) {
            f = sel->measure[i] < f ? sel->measure[i] : f;
        }
        return f;
    }
    return (uint64_t)n_cand >= 2u * (uint64_t)k ? floor : 0.0;
}

/* measure_of with every node's area looked up in area (by node id). */
static double measure_from_areas(const bvh_tree *tree, const bvh__selector *sel,
                                 bvh_select_measure m, uint32_t id, const double *area) {
    if (!is_candidate(tree, id)) {
        return -1.0;
    }
    const bvh_node *n = &tree->nodes[id];
    double an = area[id];
    if (sel->settled && sel->settled[id] == an) {
        return -1.0;
    }
    if (m == BVH_SELECT_AREA) {
        return an;
    }
    return measure_combined_areas(an, area[n->child[0]], area[n->child[1]]);
}

/* The measure-based selection on the kept measures: recomputes the dirty nodes, then
 * ranks the selectable ones (candidates not settled) exactly as a selection from
 * scratch would. Returns 0 when no node is selectable (the caller then ranks every
 * candidate, settled or not). */
static uint32_t select_kept_measure(const bvh_tree *tree, bvh__selector *sel,
                                    bvh_select_measure m, uint32_t k, uint32_t *out) {
    bvh__dirty_set *d = sel->dirty;
    double *nm = sel->node_measure;
    const double floor0 = sel->list_floor;
    /* The kept list of the nodes at or above the floor stays exact while only dirty
     * nodes change: those that rise to the floor join it, those that fall leave it
     * when it is next read. */
    const bool keep = sel->above && sel->above_valid && !d->all;
    if (d->all && sel->node_area) {
        for (uint32_t id = 0; id < tree->n_nodes; ++id) {
            nm[id] = measure_from_areas(tree, sel, m, id, sel->node_area);
        }
    } else if (d->all) {
        for (uint32_t id = 0; id < tree->n_nodes; ++id) {
            nm[id] = measure_of(tree, sel, m, id);
        }
    } else {
        for (uint32_t i = 0; i < d->n; ++i) {
            uint32_t id = d->ids[i];
            nm[id] = measure_of(tree, sel, m, id);
            if (keep && nm[id] >= floor0 && !sel->in_above[id]) {
                sel->in_above[id] = 1;
                sel->above[sel->n_above++] = id;
            }
        }
    }
    if (!keep) {
        above_clear(sel);
    }
    sel->node_area = NULL; /* out of date once nodes move; read above before listing */
    d->all = false;
    d->n = 0;
    if (++d->stamp == 0) {
        memset(d->mark, 0, sizeof(uint32_t) * tree->n_nodes);
        d->stamp = 1;
    }
    /* List the nodes at or above the floor; when fewer than k are, list all
     * selectable ones (measure >= 0) instead. Either list holds the k best-ranked. */
    double floor = floor0;
    uint32_t n_cand;
    if (keep) {
        n_cand = list_above(nm, floor, sel);
    } else {
        n_cand = list_at_least(nm, tree->n_nodes, floor, sel);
        if (sel->above && floor > 0.0) {
            above_build(sel, n_cand);
        }
    }
    if (n_cand < k && floor > 0.0) {
        floor = 0.0;
        n_cand = list_at_least(nm, tree->n_nodes, floor, sel);
    }
    if (n_cand == 0) {
        sel->list_floor = 0.0;
        above_clear(sel);
        return 0;
    }
    k = k < n_cand ? k : n_cand;
    select_top(sel->measure, sel->cand, n_cand, k);
    sel->list_floor = next_list_floor(sel, n_cand, k, floor);
    if (sel->list_floor != floor0 || floor != floor0) {
        above_clear(sel); /* built for another floor */
    }
    sort_top(sel->measure, sel->cand, k);
    for (uint32_t i = 0; i < k; ++i) {
        out[i] = sel->cand[i];
    }
    return k;
}

bool bvh__select_check_kept(const bvh_tree *tree, const bvh__selector *sel,
                            bvh_select_measure m, uint32_t *bad) {
    const bvh__dirty_set *d = sel->dirty;
    if (!d || d->all || m == BVH_SELECT_RANDOM) {
        return true;
    }
    for (uint32_t id = 0; id < tree->n_nodes; ++id) {
        if (d->mark[id] != d->stamp && sel->node_measure[id] != measure_of(tree, sel, m, id)) {
            *bad = id;
            return false;
        }
    }
    return true;
}

/* Partial Fisher-Yates: out[0, k) = k random entries of c[0, n) (k <= n). */
static void pick_random(uint32_t *c, uint32_t n, uint32_t k, uint64_t *rng, uint32_t *out) {
    for (uint32_t i = 0; i < k; ++i) {
        uint32_t j = i + bvh__rng_below(rng, n - i);
        uint32_t t = c[i];
        c[i] = c[j];
        c[j] = t;
        out[i] = c[i];
    }
}

/* Random selection by drawing node ids and keeping candidates not drawn yet: uniform
 * over the candidates without replacement, like a Fisher-Yates shuffle of their list,
 * but without listing them (about two draws per pick, as half of the nodes are
 * candidates). Gives up (returns false) after a bounded number of draws, for trees
 * where candidates are rare; the caller then lists them. */
static bool pick_random_by_id(const bvh_tree *tree, bvh__selector *sel, uint32_t k,
                              uint64_t *rng, uint32_t *out) {
    if (++sel->pick_stamp == 0) {
        memset(sel->pick_mark, 0, sizeof(uint32_t) * tree->n_nodes);
        sel->pick_stamp = 1;
    }
    const uint64_t max_draws = 64u * (uint64_t)k;
    uint32_t n = 0;
    for (uint64_t draws = 0; n < k && draws < max_draws; ++draws) {
        uint32_t id = bvh__rng_below(rng, tree->n_nodes);
        if (sel->pick_mark[id] != sel->pick_stamp && is_candidate(tree, id)) {
            sel->pick_mark[id] = sel->pick_stamp;
            out[n++] = id;
        }
    }
    return n == k;
}

uint32_t bvh__select_batch(const bvh_tree *tree, bvh__selector *sel, bvh_select_measure m,
                           uint32_t k, uint64_t *rng, uint32_t *out) {
    if (m != BVH_SELECT_RANDOM && sel->dirty) {
        uint32_t n = select_kept_measure(tree, sel, m, k, out);
        if (n > 0) {
            return n;
        }
        /* Every candidate is settled: rank them all. */
    }
    /* Drawing ids pays when the batch is a small share of the tree. */
    if (m == BVH_SELECT_RANDOM && sel->pick_mark && (uint64_t)k * 8 <= tree->n_nodes &&
        pick_random_by_id(tree, sel, k, rng, out)) {
        return k;
    }
    uint32_t n_cand = 0;
    for (uint32_t id = 0; id < tree->n_nodes; ++id) {
        if (is_candidate(tree, id)) {
            sel->cand[n_cand++] = id;
        }
    }
    if (n_cand == 0) {
        return 0;
    }
    if (k > n_cand) {
        k = n_cand;
    }
    if (m == BVH_SELECT_RANDOM) {
        pick_random(sel->cand, n_cand, k, rng, out);
        return k;
    }
    for (uint32_t i = 0; i < n_cand; ++i) {
        const bvh_node *n = &tree->nodes[sel->cand[i]];
        double an = bvh__objective_measure(sel->ep, &n->box);
        sel->measure[i] = m == BVH_SELECT_AREA ? an : measure_combined_with(tree, n, an, sel->ep);
    }
    select_top(sel->measure, sel->cand, n_cand, k);
    sort_top(sel->measure, sel->cand, k);
    for (uint32_t i = 0; i < k; ++i) {
        out[i] = sel->cand[i];
    }
    return k;
}
