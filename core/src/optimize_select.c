/* Choosing the batch of inefficient nodes for the insertion optimizer. */
#include "optimize_internal.h"

#include <stdlib.h>

/* Relative floor of the divisions in the combined measure. Zero-area children are
 * common (flat and degenerate geometry); an absolute floor lets them dominate every
 * batch while nothing can move, a floor relative to the node does not. */
#define MEASURE_FLOOR_REL 1e-3

double bvh__measure_combined(const bvh_tree *tree, uint32_t n_idx) {
    const bvh_node *n = &tree->nodes[n_idx];
    double an = bvh__node_area(n);
    if (!(an > 0.0)) {
        return 0.0;
    }
    double al = bvh__node_area(&tree->nodes[n->child[0]]);
    double ar = bvh__node_area(&tree->nodes[n->child[1]]);
    double floor = MEASURE_FLOOR_REL * an;
    double mean = 0.5 * (al + ar), lo = al < ar ? al : ar;
    double m_sum = an / (mean > floor ? mean : floor);
    double m_min = an / (lo > floor ? lo : floor);
    return m_sum * m_min * an;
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

uint32_t bvh__select_batch(const bvh_tree *tree, bvh__selector *sel, bvh_select_measure m,
                           uint32_t k, uint64_t *rng, uint32_t *out) {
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
        /* Partial Fisher-Yates over the candidate list. */
        for (uint32_t i = 0; i < k; ++i) {
            uint32_t j = i + bvh__rng_below(rng, n_cand - i);
            uint32_t t = sel->cand[i];
            sel->cand[i] = sel->cand[j];
            sel->cand[j] = t;
            out[i] = sel->cand[i];
        }
        return k;
    }
    for (uint32_t i = 0; i < n_cand; ++i) {
        uint32_t id = sel->cand[i];
        sel->measure[i] = m == BVH_SELECT_AREA ? bvh__node_area(&tree->nodes[id])
                                               : bvh__measure_combined(tree, id);
    }
    select_top(sel->measure, sel->cand, n_cand, k);
    sort_top(sel->measure, sel->cand, k);
    for (uint32_t i = 0; i < k; ++i) {
        out[i] = sel->cand[i];
    }
    return k;
}
