/* The ray sample's camera hits: a plain walk of the binary tree, nearer child first,
 * with the watertight triangle test. The hits do not depend on the traversal, so this
 * needs no flattened copy; the box test runs in double, so directions of any size (down
 * to float denormals) and axis-parallel rays are exact. */
#include "ray_sample_internal.h"
#include "raycast_internal.h"

#include <math.h>

typedef struct box_ray {
    double org[3], inv[3];
    bool zero[3]; /* direction component 0: the slab is a containment test */
} box_ray;

static void box_ray_init(const ray *r, box_ray *br) {
    for (int k = 0; k < 3; ++k) {
        br->org[k] = (double)r->org[k];
        br->zero[k] = r->dir[k] == 0.0f;
        br->inv[k] = br->zero[k] ? 0.0 : 1.0 / (double)r->dir[k];
    }
}

/* The entry distance into b within [tmin, tmax], or false for a miss. */
static bool box_hit(const box_ray *br, const aabb *b, double tmin, double tmax, double *entry) {
    for (int k = 0; k < 3; ++k) {
        if (br->zero[k]) {
            if (br->org[k] < (double)b->min[k] || br->org[k] > (double)b->max[k]) {
                return false;
            }
            continue;
        }
        double t0 = ((double)b->min[k] - br->org[k]) * br->inv[k];
        double t1 = ((double)b->max[k] - br->org[k]) * br->inv[k];
        if (t0 > t1) {
            double s = t0;
            t0 = t1;
            t1 = s;
        }
        tmin = t0 > tmin ? t0 : tmin;
        tmax = t1 < tmax ? t1 : tmax;
        if (tmin > tmax) {
            return false;
        }
    }
    *entry = tmin;
    return true;
}

typedef struct walk {
    const bvh_tree *tree;
    const mesh *m;
    const ray *r;
    box_ray br;
    ray__tri_ray tr;
    double best_t; /* nearest hit so far, else tmax */
    ray_hit *hit;
} walk;

static void leaf(walk *w, const bvh_node *n) {
    for (uint32_t s = 0; s < n->n_prims; ++s) {
        uint32_t p = w->tree->prim_idx[n->child[0] + s];
        float v[9];
        mesh_triangle(w->m, p, &v[0], &v[3], &v[6]);
        if (ray__tri_degenerate(v)) {
            continue;
        }
        double t, u, vv;
        if (!ray__tri_one(&w->tr, v, w->r->tmin, (float)w->best_t, &t, &u, &vv)) {
            continue;
        }
        /* raycast.h's rule: the smallest t, on an exact tie the lowest triangle id. */
        if (w->hit->prim_idx == RAY_NO_HIT || t < w->best_t ||
            (t == w->best_t && p < w->hit->prim_idx)) {
            w->best_t = t;
            w->hit->t = (float)t;
            w->hit->u = (float)u;
            w->hit->v = (float)vv;
            w->hit->prim_idx = p;
        }
    }
}

/* Walks the subtree at `start`; a part deeper than the stack is walked by a nested
 * call (the builders' trees are at most 128 deep, the optimizer's can be deeper). */
static void walk_from(walk *w, uint32_t start) {
    uint32_t stack[RAY_SAMPLE__STACK];
    double enter[RAY_SAMPLE__STACK];
    uint32_t sp = 0;
    stack[sp] = start;
    enter[sp++] = (double)w->r->tmin;
    while (sp > 0) {
        --sp;
        if (enter[sp] > w->best_t) {
            continue; /* a nearer hit was found since it was pushed */
        }
        const bvh_node *n = &w->tree->nodes[stack[sp]];
        if (bvh__is_leaf(n)) {
            leaf(w, n);
            continue;
        }
        double e[2];
        bool h[2];
        for (int c = 0; c < 2; ++c) {
            h[c] = box_hit(&w->br, &w->tree->nodes[n->child[c]].box, (double)w->r->tmin, w->best_t,
                           &e[c]);
        }
        int near = h[0] && h[1] ? (e[1] < e[0] ? 1 : 0) : (h[1] ? 1 : 0);
        /* The far child first, so the near one is popped next. */
        for (int k = 1; k >= 0; --k) {
            int c = k == 1 ? 1 - near : near;
            if (!h[c]) {
                continue;
            }
            if (sp == RAY_SAMPLE__STACK) {
                walk_from(w, n->child[c]);
                continue;
            }
            stack[sp] = n->child[c];
            enter[sp++] = e[c];
        }
    }
}

bool ray_sample__nearest(const bvh_tree *tree, const mesh *m, const ray *r, ray_hit *hit) {
    walk w = {.tree = tree, .m = m, .r = r, .hit = hit};
    box_ray_init(r, &w.br);
    ray__tri_setup(r->org, r->dir, &w.tr);
    w.best_t = (double)r->tmax;
    ray__hit_miss(hit);
    if (tree->n_nodes == 0 || tree->root == BVH_NONE) {
        return false;
    }
    walk_from(&w, tree->root);
    return hit->prim_idx != RAY_NO_HIT;
}
