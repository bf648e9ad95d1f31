/* POV-Ray's own box trees (docs/povray-rules.md rules 3.6.3, 3.6.4): over a mesh's faces,
 * and over the scene's objects, rebuilt as its Build_BBox_Tree / sort_and_split builds
 * them, so that a ray can be refused where one of a face's or an object's ancestor boxes
 * refuses it under POV-Ray's float box test. */
#include "tri_povray.h"

#include <stdlib.h>
#include <string.h>

/* POV-Ray's BOUND_HUGE, the start of every min / max search. */
#define HUGE_BOUND 2e10

/* One entry of sort_and_split's working array: a face's leaf box or a node made earlier. */
typedef struct item {
    pov_box box;
    uint32_t id;  /* the face index (leaf) or the tree's node index */
    bool is_leaf;
    float key;    /* the sort key of the current pass */
} item;

typedef struct builder {
    pov_tree *tree;
    uint32_t *up;
    item *f;         /* the working array: the leaves, then each node as it is made */
    uint32_t n_f, cap_f;
    item *scratch;   /* the merge sort's */
    double *left, *right; /* the area tables */
} builder;

static double box_max(const pov_box *b, int k) {
    return (double)b->ll[k] + (double)b->len[k];
}

/* find_axis, as POV-Ray has it: the upper bound it tracks takes a box's lower corner
 * (not its upper one) when the box reaches past it. */
static int find_axis(const item *f, uint32_t first, uint32_t last) {
    double mins[3] = {HUGE_BOUND, HUGE_BOUND, HUGE_BOUND};
    double maxs[3] = {-HUGE_BOUND, -HUGE_BOUND, -HUGE_BOUND};
    for (uint32_t i = first; i < last; ++i) {
        for (int k = 0; k < 3; ++k) {
            if ((double)f[i].box.ll[k] < mins[k]) {
                mins[k] = (double)f[i].box.ll[k];
            }
            if (box_max(&f[i].box, k) > maxs[k]) {
                maxs[k] = (double)f[i].box.ll[k];
            }
        }
    }
    int which = 0;
    double d = -HUGE_BOUND;
    for (int k = 0; k < 3; ++k) {
        double e = maxs[k] - mins[k];
        if (e > d) {
            d = e;
            which = k;
        }
    }
    return which;
}

/* A stable sort by key (the glibc qsort POV-Ray calls is a stable merge sort). */
static void merge_sort(item *a, item *tmp, uint32_t n) {
    for (uint32_t width = 1; width < n; width *= 2) {
        for (uint32_t lo = 0; lo < n; lo += 2 * width) {
            uint32_t mid = lo + width < n ? lo + width : n;
            uint32_t hi = lo + 2 * width < n ? lo + 2 * width : n;
            uint32_t i = lo, j = mid, k = lo;
            while (i < mid && j < hi) {
                tmp[k++] = a[j].key < a[i].key ? a[j++] : a[i++];
            }
            while (i < mid) {
                tmp[k++] = a[i++];
            }
            while (j < hi) {
                tmp[k++] = a[j++];
            }
        }
        memcpy(a, tmp, (size_t)n * sizeof *a);
    }
}

/* The surface measure of the union of f[a..b] (b included, either order), for each
 * prefix walked from a: out[i - min(a, b)]. */
static void area_table(const item *f, uint32_t a, uint32_t b, double *out) {
    double lo[3] = {HUGE_BOUND, HUGE_BOUND, HUGE_BOUND};
    double hi[3] = {-HUGE_BOUND, -HUGE_BOUND, -HUGE_BOUND};
    uint32_t base = a < b ? a : b;
    for (uint32_t i = a;; i = a < b ? i + 1 : i - 1) {
        for (int k = 0; k < 3; ++k) {
            double tmin = (double)f[i].box.ll[k], tmax = box_max(&f[i].box, k);
            lo[k] = tmin < lo[k] ? tmin : lo[k];
            hi[k] = tmax > hi[k] ? tmax : hi[k];
        }
        double l[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
        out[i - base] = l[0] * (l[1] + l[2]) + l[1] * l[2];
        if (i == b) {
            break;
        }
    }
}

static bool grow(builder *b) {
    if (b->n_f < b->cap_f) {
        return true;
    }
    uint32_t cap = b->cap_f * 2;
    item *f = realloc(b->f, (size_t)cap * sizeof *f);
    if (f == NULL) {
        return false;
    }
    b->f = f;
    b->cap_f = cap;
    return true;
}

static bool tree_push(pov_tree *t, const pov_box *box) {
    if (t->n == t->cap) {
        uint32_t cap = t->cap > 0 ? 2 * t->cap : 64;
        pov_box *nb = realloc(t->box, (size_t)cap * sizeof *nb);
        if (nb == NULL) {
            return false;
        }
        t->box = nb;
        uint32_t *np = realloc(t->parent, (size_t)cap * sizeof *np);
        if (np == NULL) {
            return false;
        }
        t->parent = np;
        bool *ni = realloc(t->infinite, (size_t)cap * sizeof *ni);
        if (ni == NULL) {
            return false;
        }
        t->infinite = ni;
        t->cap = cap;
    }
    t->box[t->n] = *box;
    t->parent[t->n] = POV_TREE_NONE;
    t->infinite[t->n] = false;
    t->n++;
    return true;
}

/* A node over f[first..last): its box is the double union of the children's, stored
 * as float(min) and float(max - min) (Make_BBox_from_min_max). */
static bool make_node(builder *b, uint32_t first, uint32_t last) {
    double lo[3] = {HUGE_BOUND, HUGE_BOUND, HUGE_BOUND};
    double hi[3] = {-HUGE_BOUND, -HUGE_BOUND, -HUGE_BOUND};
    for (uint32_t i = first; i < last; ++i) {
        for (int k = 0; k < 3; ++k) {
            double tmin = (double)b->f[i].box.ll[k], tmax = box_max(&b->f[i].box, k);
            lo[k] = tmin < lo[k] ? tmin : lo[k];
            hi[k] = tmax > hi[k] ? tmax : hi[k];
        }
    }
    pov_box box;
    for (int k = 0; k < 3; ++k) {
        box.ll[k] = (float)lo[k];
        box.len[k] = (float)(hi[k] - lo[k]);
    }
    uint32_t node = b->tree->n;
    if (!tree_push(b->tree, &box) || !grow(b)) {
        return false;
    }
    for (uint32_t i = first; i < last; ++i) {
        if (b->f[i].is_leaf) {
            b->up[b->f[i].id] = node;
        } else {
            b->tree->parent[b->f[i].id] = node;
        }
    }
    b->f[b->n_f++] = (item){.box = box, .id = node, .is_leaf = false};
    return true;
}

/* sort_and_split over f[first..last), its recursion (left range first) on an explicit
 * stack. *whole: the range became one node. */
static bool sort_and_split(builder *b, uint32_t first, uint32_t last, uint32_t *stack,
                           bool *whole) {
    uint32_t sp = 0;
    *whole = false;
    stack[sp++] = first;
    stack[sp++] = last;
    while (sp > 0) {
        uint32_t l = stack[--sp], f = stack[--sp];
        bool top = f == first && l == last;
        if (l <= f) {
            *whole = *whole || top;
            continue;
        }
        uint32_t size = l - f;
        int axis = find_axis(b->f, f, l);
        for (uint32_t i = f; i < l; ++i) {
            const pov_box *x = &b->f[i].box;
            b->f[i].key = (float)(2.0 * (double)x->ll[axis] + (double)x->len[axis]);
        }
        merge_sort(b->f + f, b->scratch, size);
        area_table(b->f, f, l - 1, b->left);
        area_table(b->f, l - 1, f, b->right);
        double best = b->right[0] * ((double)size - 3.0);
        int64_t best_loc = -1;
        for (uint32_t i = 0; i + 1 < size; ++i) {
            double v = (double)(i + 1) * b->left[i] + (double)(size - 1 - i) * b->right[i + 1];
            if (v < best) {
                best = v;
                best_loc = (int64_t)(i + f);
            }
        }
        if (size <= 4 || best_loc < 0) {
            if (!make_node(b, f, l)) {
                return false;
            }
            *whole = *whole || top;
            continue;
        }
        uint32_t mid = (uint32_t)best_loc + 1;
        stack[sp++] = mid; /* the right half after the whole left one */
        stack[sp++] = l;
        stack[sp++] = f;
        stack[sp++] = mid;
    }
    return true;
}

/* Build_BBox_Tree over the leaves leaf[0..n) (all finite). */
static bo_status build(pov_tree *tree, const pov_box *leaf, const uint32_t *id, uint32_t n,
                       uint32_t *up, bo_error *err) {
    builder b = {.tree = tree, .up = up, .cap_f = 2 * n + 2};
    b.f = malloc((size_t)b.cap_f * sizeof *b.f);
    b.scratch = malloc((size_t)b.cap_f * sizeof *b.scratch);
    b.left = malloc((size_t)b.cap_f * sizeof *b.left);
    b.right = malloc((size_t)b.cap_f * sizeof *b.right);
    /* Each split pushes two ranges for one popped: at most 4 entries per level, and a
     * level per element at worst. */
    uint32_t *stack = malloc(((size_t)4 * b.cap_f + 4) * sizeof *stack);
    bool ok = b.f != NULL && b.scratch != NULL && b.left != NULL && b.right != NULL &&
              stack != NULL;
    for (uint32_t i = 0; ok && i < n; ++i) {
        b.f[i] = (item){.box = leaf[i], .id = id != NULL ? id[i] : i, .is_leaf = true};
    }
    b.n_f = n;
    /* Build_BBox_Tree: split the newest entries again until one node holds them all. */
    uint32_t low = 0, high = n;
    bool whole = false;
    while (ok && !whole) {
        ok = sort_and_split(&b, low, high, stack, &whole);
        low = high;
        high = b.n_f;
    }
    free(stack);
    free(b.right);
    free(b.left);
    free(b.scratch);
    free(b.f);
    return ok ? BO_OK : bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for a box tree");
}

bo_status core__pov_tree_add_mesh(pov_tree *tree, const pov_tri *recs, uint32_t n, uint32_t *up,
                                  bo_error *err) {
    if (n == 0) {
        return BO_OK;
    }
    pov_box *leaf = malloc((size_t)n * sizeof *leaf);
    if (leaf == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for a mesh tree");
    }
    for (uint32_t i = 0; i < n; ++i) {
        core__pov_tri_leaf_box(&recs[i], leaf[i].ll, leaf[i].len);
    }
    bo_status st = build(tree, leaf, NULL, n, up, err);
    free(leaf);
    return st;
}

/* A node over the infinite objects ids[0..n), never box-tested. */
static bool infinite_node(pov_tree *tree, const uint32_t *ids, uint32_t n, uint32_t *up) {
    pov_box none = {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
    if (!tree_push(tree, &none)) {
        return false;
    }
    uint32_t node = tree->n - 1;
    tree->infinite[node] = true;
    for (uint32_t i = 0; i < n; ++i) {
        up[ids[i]] = node;
    }
    return true;
}

bo_status core__pov_tree_build_scene(pov_tree *tree, const pov_box *box, const bool *infinite,
                                     uint32_t n, uint32_t *up, bo_error *err) {
    pov_box *fin = malloc(((size_t)n + 1) * sizeof *fin);
    uint32_t *fin_id = malloc(((size_t)n + 1) * sizeof *fin_id);
    uint32_t *inf_id = malloc(((size_t)n + 1) * sizeof *inf_id);
    bo_status st = BO_OK;
    if (fin == NULL || fin_id == NULL || inf_id == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the scene tree");
    }
    uint32_t nf = 0, ni = 0;
    for (uint32_t i = 0; st == BO_OK && i < n; ++i) {
        up[i] = POV_TREE_NONE;
        if (infinite[i]) {
            inf_id[ni++] = i;
        } else {
            fin[nf] = box[i];
            fin_id[nf++] = i;
        }
    }
    if (st == BO_OK && nf > 0) {
        st = build(tree, fin, fin_id, nf, up, err);
    }
    if (st == BO_OK && ni > 0) {
        /* The infinite objects go into one node under the root, and the root, then
         * infinite too, is never tested (Build_BBox_Tree). */
        uint32_t root = tree->n - 1; /* the last node made is the root */
        bool ok = infinite_node(tree, inf_id, ni, up);
        if (ok && nf > 0) {
            tree->parent[tree->n - 1] = root;
            tree->infinite[root] = true;
        }
        st = ok ? BO_OK : bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the scene tree");
    }
    free(fin);
    free(fin_id);
    free(inf_id);
    return st;
}

bool core__pov_tree_reaches(const pov_tree *tree, uint32_t node, const pov_rayinfo *ri) {
    for (; node != POV_TREE_NONE; node = tree->parent[node]) {
        if (!tree->infinite[node] &&
            !core__pov_box_entered(ri, tree->box[node].ll, tree->box[node].len)) {
            return false;
        }
    }
    return true;
}

void core__pov_tree_release(pov_tree *tree) {
    free(tree->box);
    free(tree->parent);
    free(tree->infinite);
    memset(tree, 0, sizeof *tree);
}
