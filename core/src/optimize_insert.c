/* The remove-and-reinsert move of the insertion optimizer, and its branch-and-bound
 * search for the best insertion point. */
#include "optimize_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void heap_push(bvh__search_heap *h, double induced, uint32_t node) {
    uint32_t i = h->n++;
    while (i > 0) {
        uint32_t parent = (i - 1) / 2;
        if (h->items[parent].induced <= induced) {
            break;
        }
        h->items[i] = h->items[parent];
        i = parent;
    }
    h->items[i].induced = induced;
    h->items[i].node = node;
}

static bvh__heap_entry heap_pop(bvh__search_heap *h) {
    bvh__heap_entry top = h->items[0];
    bvh__heap_entry last = h->items[--h->n];
    uint32_t i = 0;
    for (;;) {
        uint32_t c = 2 * i + 1;
        if (c >= h->n) {
            break;
        }
        if (c + 1 < h->n && h->items[c + 1].induced < h->items[c].induced) {
            ++c;
        }
        if (last.induced <= h->items[c].induced) {
            break;
        }
        h->items[i] = h->items[c];
        i = c;
    }
    if (h->n) {
        h->items[i] = last;
    }
    return top;
}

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

uint32_t bvh__find_insertion(const bvh_tree *tree, const aabb *x, bvh__search_heap *heap,
                             double *cost) {
    return bvh__find_insertion_from(tree, x, BVH_NONE, heap, cost);
}

/* Induced plus direct cost (half areas) of inserting x next to node y, summed top-down
 * in the order the search sums it, so that a tie with the search's value is exact. The
 * heap's array holds the path meanwhile. */
static double cost_at(const bvh_tree *tree, const aabb *x, uint32_t y, bvh__search_heap *heap) {
    uint32_t n = 0;
    for (uint32_t a = tree->nodes[y].parent; a != BVH_NONE; a = tree->nodes[a].parent) {
        heap->items[n++].node = a;
    }
    double induced = 0.0;
    while (n-- > 0) {
        const aabb *b = &tree->nodes[heap->items[n].node].box;
        induced = (induced + union_half_area(b, x)) - aabb_half_area(b);
    }
    return induced + union_half_area(&tree->nodes[y].box, x);
}

uint32_t bvh__find_insertion_from(const bvh_tree *tree, const aabb *x, uint32_t hint,
                                  bvh__search_heap *heap, double *cost) {
    /* The search runs on half areas (every node's box is non-empty here), and reports
     * the growth in full-area units like the rest of the optimizer. */
    const double area_x = aabb_half_area(x);
    double best = INFINITY;
    uint32_t best_node = tree->root;
    /* While the hint holds the best value, a node that ties with it still wins (as the
     * first one found would without a hint): ties are common on flat geometry, and
     * keeping the subtree in place on every tie was measured to cost conference 0.3%. */
    bool hint_best = false;
    if (hint != BVH_NONE) {
        best = cost_at(tree, x, hint, heap);
        best_node = hint;
        hint_best = true;
    }
    heap->n = 0;
    heap_push(heap, 0.0, tree->root);
    while (heap->n) {
        bvh__heap_entry e = heap_pop(heap);
        /* SA(x) bounds the direct cost at any node from below, and the induced cost
         * only grows downwards: nothing left in the queue can win. */
        double bound = e.induced + area_x;
        if (bound > best || (bound == best && !hint_best)) {
            break;
        }
        const bvh_node *y = &tree->nodes[e.node];
        double total = e.induced + union_half_area(&y->box, x);
        if (total < best || (total == best && hint_best)) {
            best = total;
            best_node = e.node;
            hint_best = false;
        }
        if (!bvh__is_leaf(y)) {
            double child_induced = total - aabb_half_area(&y->box);
            double child_bound = child_induced + area_x;
            if (child_bound < best || (child_bound == best && hint_best)) {
                heap_push(heap, child_induced, y->child[0]);
                heap_push(heap, child_induced, y->child[1]);
            }
        }
    }
    *cost = 2.0 * best;
    return best_node;
}

static void save_links(bvh__mover *mv, const bvh_tree *tree, uint32_t id) {
    if (id == BVH_NONE || mv->n_undo >= BVH__UNDO_MAX) {
        return;
    }
    const bvh_node *n = &tree->nodes[id];
    mv->undo[mv->n_undo++] = (bvh__link_save){id, n->parent, n->child[0], n->child[1]};
}

/* Recomputes boxes from `start` upwards while they change; returns the summed change
 * of their areas. */
static double refit_up(bvh_tree *tree, uint32_t start) {
    double delta = 0.0;
    for (uint32_t i = start; i != BVH_NONE; i = tree->nodes[i].parent) {
        bvh_node *n = &tree->nodes[i];
        aabb b = aabb_union(tree->nodes[n->child[0]].box, tree->nodes[n->child[1]].box);
        if (aabb_equal(&b, &n->box)) {
            break;
        }
        delta += aabb_area(&b) - aabb_area(&n->box);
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
 * strictly better); returns the area change. */
static double insert_subtree(bvh_tree *tree, bvh__mover *mv, uint32_t x, uint32_t f,
                             uint32_t hint) {
    double growth;
    uint32_t y = bvh__find_insertion_from(tree, &tree->nodes[x].box, hint, &mv->heap, &growth);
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
    fn->box = aabb_union(tree->nodes[y].box, tree->nodes[x].box);
    return aabb_area(&fn->box) + refit_up(tree, yp);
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
    /* Every box that changed lies on the root path of a logged node (see the move), so
     * refitting those paths completely restores them. */
    for (uint32_t k = 0; k < mv->n_undo; ++k) {
        bvh__refit_path(tree, mv->undo[k].node);
    }
}

/* One node of the collapse plan from its children's values (collapse.c's rule). */
static void ccost_node(bvh__collapsed_costs *cc, const bvh_tree *tree, uint32_t id) {
    const bvh_node *n = &tree->nodes[id];
    double area = aabb_area(&n->box);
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

bo_status bvh__ccost_init(bvh__collapsed_costs *cc, const bvh_tree *tree,
                          const bvh_collapse_config *cfg, bo_error *err) {
    memset(cc, 0, sizeof *cc);
    const size_t nn = (size_t)tree->n_nodes + 1;
    cc->count = calloc(nn, sizeof(uint32_t));
    cc->cost = calloc(nn, sizeof(double));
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
    /* Every node counts as changed: one update from the root covers the tree. */
    cc->stamp = 1;
    for (uint32_t i = 0; i < tree->n_nodes; ++i) {
        cc->mark[i] = 1;
    }
    bvh__ccost_update(cc, tree, NULL, 0);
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
    if (n > 0) {
        if (++cc->stamp == 0) {
            memset(cc->mark, 0, sizeof(uint32_t) * tree->n_nodes);
            cc->stamp = 1;
        }
        /* Mark the union of the root paths; a walk stops where an earlier one passed. */
        for (uint32_t k = 0; k < n; ++k) {
            for (uint32_t i = nodes[k]; i != BVH_NONE && cc->mark[i] != cc->stamp;
                 i = tree->nodes[i].parent) {
                cc->mark[i] = cc->stamp;
            }
        }
    }
    /* The marked nodes form a subtree holding the root: list it breadth first, then
     * compute backwards, children before parents. */
    uint32_t n_order = 0, sp = 0;
    uint32_t *order = cc->stack;
    order[n_order++] = tree->root;
    while (sp < n_order) {
        const bvh_node *y = &tree->nodes[order[sp++]];
        if (!bvh__is_leaf(y)) {
            for (int c = 0; c < 2; ++c) {
                if (cc->mark[y->child[c]] == cc->stamp) {
                    order[n_order++] = y->child[c];
                }
            }
        }
    }
    for (uint32_t k = n_order; k-- > 0;) {
        uint32_t id = order[k];
        cc->saved_count[k] = cc->count[id];
        cc->saved_cost[k] = cc->cost[id];
        ccost_node(cc, tree, id);
    }
    cc->n_visited = n_order;
}

void bvh__ccost_restore(bvh__collapsed_costs *cc) {
    for (uint32_t k = 0; k < cc->n_visited; ++k) {
        cc->count[cc->stack[k]] = cc->saved_count[k];
        cc->cost[cc->stack[k]] = cc->saved_cost[k];
    }
    cc->n_visited = 0;
}

double bvh__ccost_value(const bvh__collapsed_costs *cc, const bvh_tree *tree) {
    return cc->cost[tree->root] / aabb_area(&tree->nodes[tree->root].box);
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

double bvh__move_node(bvh_tree *tree, bvh__mover *mv, uint32_t n_idx, bool *applied,
                      bool *kept) {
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
    save_links(mv, tree, n_idx);
    save_links(mv, tree, p);
    save_links(mv, tree, g);
    save_links(mv, tree, s);
    save_links(mv, tree, l);
    save_links(mv, tree, r);
    /* Remove: the sibling takes the parent's place; n and p become free. */
    double delta = -(bvh__node_area(n) + bvh__node_area(pn));
    replace_child(tree, g, p, s);
    delta += refit_up(tree, g);
    /* Reinsert the larger child first, each under one of the free nodes. */
    uint32_t x1 = l, x2 = r;
    if (bvh__node_area(&tree->nodes[r]) > bvh__node_area(&tree->nodes[l])) {
        x1 = r;
        x2 = l;
    }
    /* The places they were taken from: x1 next to s (in p's old place), x2 next to x1,
     * which rebuilds the tree as it was; the searches start with those as bounds. */
    delta += insert_subtree(tree, mv, x1, p, s);
    delta += insert_subtree(tree, mv, x2, n_idx, x1);
    *applied = true;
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
            mv->settled[n_idx] = bvh__node_area(&tree->nodes[n_idx]);
        }
        return 0.0;
    }
    if (mv->settled) {
        /* n and p head other subtrees after a move that gained; after one that changed
         * nothing, n is settled where it is. */
        mv->settled[n_idx] = better ? -1.0 : bvh__node_area(&tree->nodes[n_idx]);
        if (better) {
            mv->settled[p] = -1.0;
        }
    }
    *kept = true;
    return delta;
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
