/* The remove-and-reinsert move of the insertion optimizer, and its branch-and-bound
 * search for the best insertion point. */
#include "optimize_endpoints_internal.h"
#include "optimize_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* The search's binary min-heap. The pushes and pops are those of a plain binary heap
 * and must stay so: entries with equal keys (siblings always have them) leave in an
 * order that depends on this exact algorithm, and the first of tied nodes wins. The
 * array and its size are passed apart so they stay in registers (a store through
 * items could otherwise alias the size). */
static inline void heap_push(bvh__heap_entry *items, uint32_t *n, double induced, uint32_t node) {
    uint32_t i = (*n)++;
    while (i > 0) {
        uint32_t parent = (i - 1) / 2;
        if (items[parent].induced <= induced) {
            break;
        }
        items[i] = items[parent];
        i = parent;
    }
    items[i].induced = induced;
    items[i].node = node;
}

static inline bvh__heap_entry heap_pop(bvh__heap_entry *items, uint32_t *n_io) {
    bvh__heap_entry top = items[0];
    uint32_t n = --*n_io;
    bvh__heap_entry last = items[n];
    uint32_t i = 0;
    for (;;) {
        uint32_t c = 2 * i + 1;
        if (c >= n) {
            break;
        }
        if (c + 1 < n && items[c + 1].induced < items[c].induced) {
            ++c;
        }
        if (last.induced <= items[c].induced) {
            break;
        }
        items[i] = items[c];
        i = c;
    }
    if (n) {
        items[i] = last;
    }
    return top;
}

/* The search's box arithmetic, four lanes at a time where SSE2 is there (every
 * x86-64): the same float min/max, double differences and sums as union_half_area
 * and aabb_half_area, so the values are bit-identical, without their branches. A box
 * is held as two overlapping loads, lo = (min0, min1, min2, max0) and
 * hi = (min2, max0, max1, max2), which stay inside the aabb. */
#if defined(__SSE2__)
typedef struct search_box {
    __m128 lo, hi;
} search_box;

static inline search_box search_box_load(const aabb *b) {
    search_box r = {_mm_loadu_ps(&b->min[0]), _mm_loadu_ps(&b->min[2])};
    return r;
}

/* Half area of the box with min lanes 0..2 of lo and max lanes 1..3 of hi. */
static inline double search_half_area(__m128 lo, __m128 hi) {
    __m128 mx = _mm_shuffle_ps(hi, hi, _MM_SHUFFLE(0, 3, 2, 1));
    __m128d d01 = _mm_sub_pd(_mm_cvtps_pd(mx), _mm_cvtps_pd(lo));
    __m128d d2 = _mm_sub_sd(_mm_cvtss_sd(d01, _mm_movehl_ps(mx, mx)),
                            _mm_cvtss_sd(d01, _mm_movehl_ps(lo, lo)));
    double dx = _mm_cvtsd_f64(d01);
    double dy = _mm_cvtsd_f64(_mm_unpackhi_pd(d01, d01));
    double dz = _mm_cvtsd_f64(d2);
    return dx * dy + dy * dz + dz * dx;
}

/* union_half_area(y, x) */
static inline double search_union_half_area(search_box y, search_box x) {
    return search_half_area(_mm_min_ps(y.lo, x.lo), _mm_max_ps(y.hi, x.hi));
}

/* aabb_half_area(y) */
static inline double search_own_half_area(search_box y) {
    return search_half_area(y.lo, y.hi);
}
#else
/* Half surface area of the union of two non-empty boxes, without building it. */
static inline double union_half_area(const aabb *a, const aabb *b) {
    double dx = (double)(a->max[0] > b->max[0] ? a->max[0] : b->max[0]) -
                (double)(a->min[0] < b->min[0] ? a->min[0] : b->min[0]);
    double dy = (double)(a->max[1] > b->max[1] ? a->max[1] : b->max[1]) -
                (double)(a->min[1] < b->min[1] ? a->min[1] : b->min[1]);
    double dz = (double)(a->max[2] > b->max[2] ? a->max[2] : b->max[2]) -
                (double)(a->min[2] < b->min[2] ? a->min[2] : b->min[2]);
    return dx * dy + dy * dz + dz * dx;
}

typedef struct search_box {
    const aabb *b;
} search_box;

static inline search_box search_box_load(const aabb *b) {
    search_box r = {b};
    return r;
}

static inline double search_union_half_area(search_box y, search_box x) {
    return union_half_area(y.b, x.b);
}

static inline double search_own_half_area(search_box y) {
    return aabb_half_area(y.b);
}
#endif

/* The search below is written once over the objective's measure, ep: NULL (a constant
 * at each instantiation, so that the SAH search compiles to exactly the area
 * arithmetic above, with no test per area) or the SAH-EP grid (m' / 2 in place of the
 * half area). */
#if defined(__GNUC__)
#define SEARCH_INLINE static inline __attribute__((always_inline))
#else
#define SEARCH_INLINE static inline
#endif

/* The union's box, rebuilt from the lanes (the EP count needs its bounds). */
SEARCH_INLINE aabb search_union_box(search_box y, search_box x) {
    aabb u;
#if defined(__SSE2__)
    float f[8];
    _mm_storeu_ps(f, _mm_min_ps(y.lo, x.lo));
    _mm_storeu_ps(f + 4, _mm_max_ps(y.hi, x.hi));
    /* f = (min0, min1, min2, max0 | min2, max0, max1, max2) */
    u.min[0] = f[0], u.min[1] = f[1], u.min[2] = f[2];
    u.max[0] = f[5], u.max[1] = f[6], u.max[2] = f[7];
#else
    u = aabb_union(*y.b, *x.b);
#endif
    return u;
}

/* Half measure of y u x. */
SEARCH_INLINE double search_union_half(search_box y, search_box x, const bvh__ep_grid *ep) {
    double h = search_union_half_area(y, x);
    if (!ep) {
        return h;
    }
    aabb u = search_union_box(y, x);
    return bvh__ep_half_measure(ep, &u, h);
}

/* Half measure of y, whose box is at yb. */
SEARCH_INLINE double search_own_half(search_box y, const aabb *yb, const bvh__ep_grid *ep) {
    double h = search_own_half_area(y);
    return ep ? bvh__ep_half_measure(ep, yb, h) : h;
}

uint32_t bvh__find_insertion(const bvh_tree *tree, const aabb *x, bvh__search_heap *heap,
                             double *cost) {
    return bvh__find_insertion_from(tree, x, BVH_NONE, heap, cost);
}

/* Induced plus direct cost (half areas) of inserting x next to node y, summed top-down
 * in the order the search sums it, so that a tie with the search's value is exact. The
 * heap's array holds the path meanwhile. */
SEARCH_INLINE double cost_at(const bvh_tree *tree, const aabb *x, uint32_t y,
                             bvh__search_heap *heap, const bvh__ep_grid *ep) {
    uint32_t n = 0;
    for (uint32_t a = tree->nodes[y].parent; a != BVH_NONE; a = tree->nodes[a].parent) {
        heap->items[n++].node = a;
    }
    const search_box xb = search_box_load(x);
    double induced = 0.0;
    while (n-- > 0) {
        const aabb *box = &tree->nodes[heap->items[n].node].box;
        search_box b = search_box_load(box);
        induced = (induced + search_union_half(b, xb, ep)) - search_own_half(b, box, ep);
    }
    return induced + search_union_half(search_box_load(&tree->nodes[y].box), xb, ep);
}

/* The search's state between pops. */
typedef struct search_state {
    const bvh_node *nodes;
    search_box xb;
    double area_x;
    bvh__heap_entry *items;
    uint32_t n;
    double best;
    uint32_t best_node;
} search_state;

/* One pop of the search. hint_best (a constant at each call, so each phase compiles
 * to its own loop): the hint holds the best value, and a node that ties with it
 * still wins. Returns 0 when nothing left in the queue can win, 2 when the popped
 * node took the best value (the hint's phase is then over), else 1. */
SEARCH_INLINE int search_pop(search_state *st, const bool hint_best, const bvh__ep_grid *ep) {
    bvh__heap_entry e = heap_pop(st->items, &st->n);
    /* SA(x) bounds the direct cost at any node from below, and the induced cost
     * only grows downwards: nothing left in the queue can win. */
    double bound = e.induced + st->area_x;
    if (hint_best ? bound > st->best : bound >= st->best) {
        return 0;
    }
    const bvh_node *y = &st->nodes[e.node];
    search_box yb = search_box_load(&y->box);
    double total = e.induced + search_union_half(yb, st->xb, ep);
    int took = 1;
    if (hint_best ? total <= st->best : total < st->best) {
        st->best = total;
        st->best_node = e.node;
        took = 2;
    }
    if (!bvh__is_leaf(y)) {
        double child_induced = total - search_own_half(yb, &y->box, ep);
        double child_bound = child_induced + st->area_x;
        /* Ties may still win only while the hint holds the best value (took == 2 ends
           that). */
        bool ties_win = hint_best && took != 2;
        if (ties_win ? child_bound <= st->best : child_bound < st->best) {
            heap_push(st->items, &st->n, child_induced, y->child[0]);
            heap_push(st->items, &st->n, child_induced, y->child[1]);
        }
    }
    return took;
}

SEARCH_INLINE uint32_t find_insertion(const bvh_tree *tree, const bvh__ep_grid *ep, const aabb *x,
                                      uint32_t hint, bvh__search_heap *heap, double *cost) {
    /* The search runs on half areas (every node's box is non-empty here), and reports
     * the growth in full-area units like the rest of the optimizer. */
    const double half_x = ep ? bvh__ep_half_measure(ep, x, aabb_half_area(x)) : aabb_half_area(x);
    search_state st = {tree->nodes, search_box_load(x), half_x,    heap->items,
                       0,           (double)INFINITY,   tree->root};
    /* While the hint holds the best value, a node that ties with it still wins (as the
     * first one found would without a hint): ties are common on flat geometry, and
     * keeping the subtree in place on every tie was measured to cost conference 0.3%. */
    bool hint_best = false;
    if (hint != BVH_NONE) {
        st.best = cost_at(tree, x, hint, heap, ep);
        st.best_node = hint;
        hint_best = true;
    }
    heap_push(st.items, &st.n, 0.0, tree->root);
    int r = 1;
    while (hint_best && st.n && r == 1) {
        r = search_pop(&st, true, ep);
    }
    while (st.n && r != 0) {
        r = search_pop(&st, false, ep);
    }
    heap->n = st.n;
    *cost = 2.0 * st.best;
    return st.best_node;
}

uint32_t bvh__find_insertion_from(const bvh_tree *tree, const aabb *x, uint32_t hint,
                                  bvh__search_heap *heap, double *cost) {
    return find_insertion(tree, NULL, x, hint, heap, cost);
}

uint32_t bvh__find_insertion_ep_from(const bvh_tree *tree, const bvh__ep_grid *ep, const aabb *x,
                                     uint32_t hint, bvh__search_heap *heap, double *cost) {
    return find_insertion(tree, ep, x, hint, heap, cost);
}

bo_status bvh__mover_init(bvh__mover *mv, uint32_t n_nodes) {
    memset(mv, 0, sizeof *mv);
    mv->heap.items = malloc(sizeof(bvh__heap_entry) * ((size_t)n_nodes + 1));
    mv->heap.cap = n_nodes + 1;
    mv->box_log = malloc(sizeof(bvh__box_save) * BVH__BOX_LOG_MAX);
    mv->cap_box = BVH__BOX_LOG_MAX;
    return mv->heap.items && mv->box_log ? BO_OK : BO_ERR_NOMEM;
}

void bvh__mover_free(bvh__mover *mv) {
    free(mv->box_log);
    free(mv->heap.items);
    mv->box_log = NULL;
    mv->heap.items = NULL;
}

static void save_links(bvh__mover *mv, const bvh_tree *tree, uint32_t id) {
    if (id == BVH_NONE || mv->n_undo >= BVH__UNDO_MAX) {
        return;
    }
    const bvh_node *n = &tree->nodes[id];
    mv->undo[mv->n_undo++] = (bvh__link_save){id, n->parent, n->child[0], n->child[1]};
}

/* Remembers node id's box before the move overwrites it. A full log stops logging
 * (n_box = cap_box + 1), and the undo then refits instead. */
static inline void save_box(bvh__mover *mv, const bvh_node *n, uint32_t id) {
    if (mv->n_box < mv->cap_box) {
        mv->box_log[mv->n_box].box = n->box;
        mv->box_log[mv->n_box].node = id;
        ++mv->n_box;
    } else {
        mv->n_box = mv->cap_box + 1;
    }
}

/* aabb_equal, inlined: refit_up asks it once per step. */
static inline bool same_box(const aabb *a, const aabb *b) {
    return a->min[0] == b->min[0] && a->min[1] == b->min[1] && a->min[2] == b->min[2] &&
           a->max[0] == b->max[0] && a->max[1] == b->max[1] && a->max[2] == b->max[2];
}

/* Recomputes boxes from `start` upwards while they change; returns the summed change
 * of their areas. */
static double refit_up(bvh_tree *tree, bvh__mover *mv, uint32_t start) {
    double delta = 0.0;
    for (uint32_t i = start; i != BVH_NONE; i = tree->nodes[i].parent) {
        bvh_node *n = &tree->nodes[i];
        aabb b = aabb_union(tree->nodes[n->child[0]].box, tree->nodes[n->child[1]].box);
        if (same_box(&b, &n->box)) {
            break;
        }
        delta += bvh__objective_measure(mv->ep, &b) - bvh__objective_measure(mv->ep, &n->box);
        save_box(mv, n, i);
        n->box = b;
    }
    return delta;
}

static void replace_child(bvh_tree *tree, uint32_t parent, uint32_t old_child,
                          uint32_t new_child) {
    if (parent == BVH_NONE) {
        tree->root = new_child;
    } else {
        bvh_node *p = &tree->nodes[parent];
        p->child[p->child[0] == old_child ? 0 : 1] = new_child;
    }
    tree->nodes[new_child].parent = parent;
}

/* Puts subtree x under the free node f, next to the best node (hint unless another is
 * strictly better), or next to `fixed` when that is not BVH_NONE (no search); returns
 * the area change, and the node x went next to in *y_out. */
static double insert_subtree(bvh_tree *tree, bvh__mover *mv, uint32_t x, uint32_t f,
                             uint32_t hint, uint32_t fixed, uint32_t *y_out) {
    double growth;
    const aabb *xb = &tree->nodes[x].box;
    uint32_t y = fixed;
    if (y == BVH_NONE) {
        y = mv->ep ? bvh__find_insertion_ep_from(tree, mv->ep, xb, hint, &mv->heap, &growth)
                   : bvh__find_insertion_from(tree, xb, hint, &mv->heap, &growth);
    }
    *y_out = y;
    uint32_t yp = tree->nodes[y].parent;
    save_links(mv, tree, y);
    save_links(mv, tree, yp);
    save_links(mv, tree, f);
    save_links(mv, tree, x);
    replace_child(tree, yp, y, f);
    bvh_node *fn = &tree->nodes[f];
    fn->n_prims = 0;
    fn->child[0] = y;
    fn->child[1] = x;
    tree->nodes[y].parent = f;
    tree->nodes[x].parent = f;
    save_box(mv, fn, f);
    fn->box = aabb_union(tree->nodes[y].box, tree->nodes[x].box);
    return bvh__objective_measure(mv->ep, &fn->box) + refit_up(tree, mv, yp);
}

static void undo_move(bvh_tree *tree, bvh__mover *mv, uint32_t old_root) {
    for (uint32_t k = mv->n_undo; k-- > 0;) {
        const bvh__link_save *s = &mv->undo[k];
        bvh_node *n = &tree->nodes[s->node];
        n->parent = s->parent;
        n->child[0] = s->child0;
        n->child[1] = s->child1;
    }
    tree->root = old_root;
    if (mv->n_box <= mv->cap_box) {
        /* Newest first, so a box overwritten twice ends with its value before the move. */
        for (uint32_t k = mv->n_box; k-- > 0;) {
            tree->nodes[mv->box_log[k].node].box = mv->box_log[k].box;
        }
        return;
    }
    /* Every box that changed lies on the root path of a logged node (see the move), so
     * refitting those paths completely restores them. */
    for (uint32_t k = 0; k < mv->n_undo; ++k) {
        bvh__refit_path(tree, mv->undo[k].node);
    }
}

/* One node of the collapse plan from its children's values (collapse.c's rule), with
 * the node's area given. */
static inline void ccost_node_area(bvh__collapsed_costs *cc, const bvh_tree *tree, uint32_t id,
                                   double area) {
    const bvh_node *n = &tree->nodes[id];
    if (bvh__is_leaf(n)) {
        cc->count[id] = n->n_prims;
        cc->cost[id] = cc->ci * area * (double)n->n_prims;
        return;
    }
    uint32_t l = n->child[0], r = n->child[1];
    uint32_t count = cc->count[l] + cc->count[r];
    double split_cost = cc->ct * area + cc->cost[l] + cc->cost[r];
    double leaf_cost = cc->ci * area * (double)count;
    cc->count[id] = count;
    cc->cost[id] = count <= cc->max_leaf && leaf_cost <= split_cost ? leaf_cost : split_cost;
}

static inline void ccost_node(bvh__collapsed_costs *cc, const bvh_tree *tree, uint32_t id) {
    ccost_node_area(cc, tree, id, bvh__node_area(&tree->nodes[id]));
}

bo_status bvh__ccost_init(bvh__collapsed_costs *cc, const bvh_tree *tree,
                          const bvh_collapse_config *cfg, const double *area, bo_error *err) {
    memset(cc, 0, sizeof *cc);
    const size_t nn = (size_t)tree->n_nodes + 1;
    /* count and cost are written for every node of the tree below; mark must start
     * below the first update's stamp. */
    cc->count = malloc(sizeof(uint32_t) * nn);
    cc->cost = malloc(sizeof(double) * nn);
    cc->mark = calloc(nn, sizeof(uint32_t));
    cc->stack = malloc(sizeof(uint32_t) * nn);
    cc->saved_count = malloc(sizeof(uint32_t) * nn);
    cc->saved_cost = malloc(sizeof(double) * nn);
    if (!cc->count || !cc->cost || !cc->mark || !cc->stack || !cc->saved_count ||
        !cc->saved_cost) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the collapsed costs of %u nodes",
                            tree->n_nodes);
    }
    cc->max_leaf = cfg->max_leaf_size;
    cc->ct = cfg->cost.ct;
    cc->ci = cfg->cost.ci;
    /* The whole tree, children before parents: the update's formula without its
     * marks and saved values (nothing is restored to before the start). */
    cc->stamp = 1;
    cc->n_visited = 0;
    /* The builders store parents before children, so the array walked backwards is
     * such an order, and a sequential one. */
    bool parents_first = true;
    for (uint32_t i = tree->n_nodes; i-- > 0 && parents_first;) {
        const bvh_node *y = &tree->nodes[i];
        if (!bvh__is_leaf(y) && (y->child[0] <= i || y->child[1] <= i)) {
            parents_first = false;
        } else {
            ccost_node_area(cc, tree, i, area ? area[i] : bvh__node_area(y));
        }
    }
    if (parents_first) {
        return BO_OK;
    }
    /* Any other layout: preorder walked backwards. */
    uint32_t *order = cc->stack, *pending = cc->saved_count;
    uint32_t n_order = 0, sp = 0;
    pending[sp++] = tree->root;
    while (sp) {
        uint32_t id = pending[--sp];
        order[n_order++] = id;
        const bvh_node *y = &tree->nodes[id];
        if (!bvh__is_leaf(y)) {
            pending[sp++] = y->child[1];
            pending[sp++] = y->child[0];
        }
    }
    for (uint32_t k = n_order; k-- > 0;) {
        ccost_node(cc, tree, order[k]);
    }
    return BO_OK;
}

void bvh__ccost_free(bvh__collapsed_costs *cc) {
    free(cc->saved_cost);
    free(cc->saved_count);
    free(cc->stack);
    free(cc->mark);
    free(cc->cost);
    free(cc->count);
    memset(cc, 0, sizeof *cc);
}

void bvh__ccost_update(bvh__collapsed_costs *cc, const bvh_tree *tree, const uint32_t *nodes,
                       uint32_t n) {
    if (++cc->stamp == 0) {
        memset(cc->mark, 0, sizeof(uint32_t) * tree->n_nodes);
        cc->stamp = 1;
    }
    /* List the union of the root paths, walk by walk, each bottom-up; a walk stops
     * where an earlier one passed. A later walk ends below a node of an earlier one,
     * and every marked child of a node was listed by its own walk or a later one, so
     * the walks taken last to first, each bottom-up, put children before parents. */
    uint32_t walk_start[BVH__UNDO_MAX + 1];
    uint32_t n_walks = 0, n_visited = 0;
    uint32_t *visit = cc->stack;
    for (uint32_t k = 0; k < n; ++k) {
        walk_start[n_walks++] = n_visited;
        for (uint32_t i = nodes[k]; i != BVH_NONE && cc->mark[i] != cc->stamp;
             i = tree->nodes[i].parent) {
            cc->mark[i] = cc->stamp;
            visit[n_visited++] = i;
        }
    }
    walk_start[n_walks] = n_visited;
    for (uint32_t w = n_walks; w-- > 0;) {
        for (uint32_t k = walk_start[w]; k < walk_start[w + 1]; ++k) {
            uint32_t id = visit[k];
            cc->saved_count[k] = cc->count[id];
            cc->saved_cost[k] = cc->cost[id];
            ccost_node(cc, tree, id);
        }
    }
    cc->n_visited = n_visited;
}

void bvh__ccost_restore(bvh__collapsed_costs *cc) {
    for (uint32_t k = 0; k < cc->n_visited; ++k) {
        cc->count[cc->stack[k]] = cc->saved_count[k];
        cc->cost[cc->stack[k]] = cc->saved_cost[k];
    }
    cc->n_visited = 0;
}

double bvh__ccost_value(const bvh__collapsed_costs *cc, const bvh_tree *tree) {
    return cc->cost[tree->root] / bvh__box_area(&tree->nodes[tree->root].box);
}

/* The nodes a move relinked, for the collapsed-cost update. */
static void ccost_update_logged(bvh__collapsed_costs *cc, const bvh_tree *tree,
                                const bvh__mover *mv) {
    uint32_t ids[BVH__UNDO_MAX];
    for (uint32_t k = 0; k < mv->n_undo; ++k) {
        ids[k] = mv->undo[k].node;
    }
    bvh__ccost_update(cc, tree, ids, mv->n_undo);
}

/* The move's targets: where x1 and x2 go (BVH_NONE: searched), and, in probe mode,
 * where they went, and the move is always undone afterwards. */
typedef struct move_targets {
    uint32_t fixed[2];
    uint32_t found[2];
    bool probe;
    bool identity; /* probe mode: the targets rebuild the tree as it was */
} move_targets;

static double move_node(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, move_targets *t,
                        bool *applied, bool *kept) {
    *applied = false;
    *kept = false;
    bvh_node *n = &tree->nodes[n_idx];
    if (bvh__is_leaf(n) || n->parent == BVH_NONE) {
        return 0.0;
    }
    uint32_t p = n->parent;
    uint32_t g = tree->nodes[p].parent;
    if (g == BVH_NONE) {
        return 0.0;
    }
    const uint32_t old_root = tree->root;
    bvh_node *pn = &tree->nodes[p];
    uint32_t s = pn->child[0] == n_idx ? pn->child[1] : pn->child[0];
    uint32_t l = n->child[0], r = n->child[1];
    mv->n_undo = 0;
    /* Without a log, every move counts as overflowing it. */
    mv->n_box = mv->box_log ? 0 : mv->cap_box + 1;
    save_links(mv, tree, n_idx);
    save_links(mv, tree, p);
    save_links(mv, tree, g);
    save_links(mv, tree, s);
    save_links(mv, tree, l);
    save_links(mv, tree, r);
    /* Remove: the sibling takes the parent's place; n and p become free. */
    double delta =
        -(bvh__objective_measure(mv->ep, &n->box) + bvh__objective_measure(mv->ep, &pn->box));
    replace_child(tree, g, p, s);
    delta += refit_up(tree, mv, g);
    /* Reinsert the larger child first, each under one of the free nodes. */
    uint32_t x1 = l, x2 = r;
    if (bvh__objective_measure(mv->ep, &tree->nodes[r].box) >
        bvh__objective_measure(mv->ep, &tree->nodes[l].box)) {
        x1 = r;
        x2 = l;
    }
    /* The places they were taken from: x1 next to s (in p's old place), x2 next to x1,
     * which rebuilds the tree as it was; the searches start with those as bounds. */
    delta += insert_subtree(tree, mv, x1, p, s, t->fixed[0], &t->found[0]);
    delta += insert_subtree(tree, mv, x2, n_idx, x1, t->fixed[1], &t->found[1]);
    *applied = true;
    if (t->probe) {
        /* The tree as it was, whatever the move gained; the caller judges it later. */
        t->identity = t->found[0] == s && t->found[1] == x1;
        undo_move(tree, mv, old_root);
        return delta;
    }
    bool worse = delta > 0.0, better = delta < 0.0;
    if (mv->cc) {
        /* The tree's root box cannot change (same primitives), so the area-weighted
         * costs at the root compare directly. */
        double before = mv->cc->cost[old_root];
        ccost_update_logged(mv->cc, tree, mv);
        double after = mv->cc->cost[tree->root];
        worse = after > before || (after == before && delta > 0.0);
        better = after < before || (after == before && delta < 0.0);
    }
    if (mv->dirty && !worse) {
        /* Walked in the tree as it now stands, so every listed node's ancestors are
         * listed too (a later walk may stop at it). */
        if (tree->root != old_root) {
            mv->dirty->all = true;
        }
        for (uint32_t k = 0; k < mv->n_undo; ++k) {
            bvh__dirty_add_path(mv->dirty, tree, mv->undo[k].node);
        }
    }
    if (worse) {
        undo_move(tree, mv, old_root);
        if (mv->dirty) {
            bvh__dirty_add_path(mv->dirty, tree, n_idx); /* its settled mark changes */
        }
        if (mv->cc) {
            bvh__ccost_restore(mv->cc);
        }
        if (mv->settled) {
            mv->settled[n_idx] = bvh__objective_measure(mv->ep, &tree->nodes[n_idx].box);
        }
        return 0.0;
    }
    if (mv->settled) {
        /* n and p head other subtrees after a move that gained; after one that changed
         * nothing, n is settled where it is. */
        mv->settled[n_idx] =
            better ? -1.0 : bvh__objective_measure(mv->ep, &tree->nodes[n_idx].box);
        if (better) {
            mv->settled[p] = -1.0;
        }
    }
    *kept = true;
    return delta;
}

double bvh__move_node(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, bool *applied,
                      bool *kept) {
    move_targets t = {{BVH_NONE, BVH_NONE}, {BVH_NONE, BVH_NONE}, false, false};
    return move_node(tree, mv, n_idx, &t, applied, kept);
}

double bvh__move_probe(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, bool *applied,
                       uint32_t *y1, uint32_t *y2, bool *identity) {
    move_targets t = {{BVH_NONE, BVH_NONE}, {BVH_NONE, BVH_NONE}, true, false};
    bool kept;
    double d = move_node(tree, mv, n_idx, &t, applied, &kept);
    *y1 = t.found[0];
    *y2 = t.found[1];
    *identity = t.identity;
    return d;
}

double bvh__move_node_to(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, uint32_t y1,
                         uint32_t y2, bool *applied, bool *kept) {
    move_targets t = {{y1, y2}, {BVH_NONE, BVH_NONE}, false, false};
    return move_node(tree, mv, n_idx, &t, applied, kept);
}

double bvh__inner_measure_sum(const bvh_tree *tree, const bvh__ep_grid *ep) {
    double s = 0.0;
    for (uint32_t i = 0; i < tree->n_nodes; ++i) {
        if (!bvh__is_leaf(&tree->nodes[i])) {
            s += bvh__objective_measure(ep, &tree->nodes[i].box);
        }
    }
    return s;
}

double bvh__inner_area_sum(const bvh_tree *tree) {
    double s = 0.0;
    for (uint32_t i = 0; i < tree->n_nodes; ++i) {
        if (!bvh__is_leaf(&tree->nodes[i])) {
            s += bvh__node_area(&tree->nodes[i]);
        }
    }
    return s;
}
