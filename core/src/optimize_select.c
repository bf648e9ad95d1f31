/* Choosing the batch of inefficient nodes for the insertion optimizer. */
#include "optimize_internal.h"

#include <stdlib.h>
#include <string.h>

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

static bool is_settled(const bvh_tree *tree, const double *settled, uint32_t id) {
    return settled && settled[id] == bvh__node_area(&tree->nodes[id]);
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
    if (!is_candidate(tree, id) || is_settled(tree, sel->settled, id)) {
        return -1.0;
    }
    return m == BVH_SELECT_AREA ? bvh__node_area(&tree->nodes[id])
                                : bvh__measure_combined(tree, id);
}

/* The measure-based selection on the kept measures: recomputes the dirty nodes, then
 * ranks the selectable ones (candidates not settled) exactly as a selection from
 * scratch would. Returns 0 when no node is selectable (the caller then ranks every
 * candidate, settled or not). */
static uint32_t select_kept_measure(const bvh_tree *tree, bvh__selector *sel,
                                    bvh_select_measure m, uint32_t k, uint32_t *out) {
    bvh__dirty_set *d = sel->dirty;
    double *nm = sel->node_measure;
    if (d->all) {
        for (uint32_t id = 0; id < tree->n_nodes; ++id) {
            nm[id] = measure_of(tree, sel, m, id);
        }
    } else {
        for (uint32_t i = 0; i < d->n; ++i) {
            nm[d->ids[i]] = measure_of(tree, sel, m, d->ids[i]);
        }
    }
    d->all = false;
    d->n = 0;
    if (++d->stamp == 0) {
        memset(d->mark, 0, sizeof(uint32_t) * tree->n_nodes);
        d->stamp = 1;
    }
    uint32_t n_cand = 0;
    for (uint32_t id = 0; id < tree->n_nodes; ++id) {
        if (nm[id] >= 0.0) {
            sel->cand[n_cand] = id;
            sel->measure[n_cand++] = nm[id];
        }
    }
    if (n_cand == 0) {
        return 0;
    }
    k = k < n_cand ? k : n_cand;
    select_top(sel->measure, sel->cand, n_cand, k);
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
