/* The top-down driver: splits nodes with a builder's split function until every leaf
 * holds one primitive, then refits the boxes. On one thread, depth-first. On a team,
 * in three phases:
 *
 * 1. Team splits: while some pending node has at least tuning.team_min primitives, the
 *    largest is split by all threads together (the builder's split_team: parallel
 *    binning or sweeping and partitioning). Only there is there too little to share
 *    out, and one thread working alone on the root would bound the speed-up.
 * 2. Subtrees: the pending nodes, largest first, are taken by the threads from a shared
 *    stack and built depth-first, each thread alone; a right child of at least
 *    tuning.spawn_min primitives goes back on the stack when a thread is idle.
 * 3. Refit: each phase-2 subtree by one thread, then the team-split nodes, children
 *    before parents.
 *
 * Node ids come from slot counts alone (bvh__task), every split is the builder's one
 * function of its slots, and the refit takes unions in a fixed order, so the tree is
 * the same, bit for bit, for any team size and any thresholds. */
#include "build_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>

/* Depth-first stack: one pending right child per level. Splits stop choosing freely at
 * BVH__BUILD_MAX_DEPTH and halve after it, so depth stays below this for n < 2^32. */
#define STACK_MAX (BVH__BUILD_MAX_DEPTH + 64u)

void bvh__build_tuning_defaults(uint32_t n_prims, uint32_t n_threads, bvh__build_tuning *out) {
    /* A team split makes extra passes and crosses a few barriers: worth it on big nodes
     * only, and only until there is enough to go round (two nodes per thread). */
    uint32_t share = n_threads > 1 ? n_prims / (2 * n_threads) : n_prims;
    out->par_min = 4096;
    out->team_min = share > 16384u ? share : 16384u;
    out->spawn_min = 2048;
}

typedef struct driver {
    bvh_tree *tree;
    const bvh__builder_ops *ops;
    bvh__team *team;
    bvh__build_tuning tuning;
    bvh__task *stacks; /* STACK_MAX per thread */
    /* Phase 1, written by thread 0 between barriers. */
    bvh__task *frontier; /* the pending nodes */
    uint32_t n_frontier;
    uint32_t *team_nodes; /* the team-split nodes, in split order */
    uint32_t n_team_nodes;
    bvh__task cur;
    uint32_t cur_idx;
    bool have_cur;
    /* Phase 2. */
    pthread_mutex_t lock;
    pthread_cond_t cond;
    bvh__task *queue;
    uint32_t n_queue, cap_queue;
    uint32_t n_active; /* threads building a subtree */
    atomic_uint n_idle;
    /* Phase 3. */
    atomic_uint next_refit;
    /* The first bad split (under lock when threaded). */
    atomic_bool failed;
    bvh__task bad_task;
    uint32_t bad_mid;
    bool stack_overflow;
} driver;

static void note_failure(driver *d, const bvh__task *t, uint32_t mid, bool overflow) {
    if (d->team) {
        pthread_mutex_lock(&d->lock);
    }
    if (!atomic_load(&d->failed)) {
        d->bad_task = *t;
        d->bad_mid = mid;
        d->stack_overflow = overflow;
        atomic_store(&d->failed, true);
    }
    if (d->team) {
        pthread_cond_broadcast(&d->cond);
        pthread_mutex_unlock(&d->lock);
    }
}

static void make_leaf(bvh_tree *tree, const bvh__task *t) {
    bvh_node *node = &tree->nodes[t->node];
    node->n_prims = 1;
    node->child[0] = t->begin;
    node->child[1] = 0;
}

/* Writes t's node as split at mid and returns its children's tasks. */
static void link_children(bvh_tree *tree, const bvh__task *t, uint32_t mid, bvh__task *l,
                          bvh__task *r) {
    uint32_t li = t->first_child, ri = t->first_child + 1;
    bvh_node *node = &tree->nodes[t->node];
    node->n_prims = 0;
    node->child[0] = li;
    node->child[1] = ri;
    tree->nodes[li].parent = t->node;
    tree->nodes[ri].parent = t->node;
    /* The left subtree's 2(mid - begin) - 1 nodes are li and the ids from
     * first_child + 2; the right one's descendants follow them. */
    *l = (bvh__task){li, t->begin, mid, t->depth + 1, t->first_child + 2};
    *r = (bvh__task){ri, mid, t->end, t->depth + 1, t->first_child + 2 * (mid - t->begin)};
}

/* Hands t to an idle thread; false when none is idle or the stack is full. */
static bool try_spawn(driver *d, const bvh__task *t) {
    if (atomic_load_explicit(&d->n_idle, memory_order_relaxed) == 0) {
        return false;
    }
    pthread_mutex_lock(&d->lock);
    bool ok = d->n_queue < d->cap_queue;
    if (ok) {
        d->queue[d->n_queue++] = *t;
        pthread_cond_signal(&d->cond);
    }
    pthread_mutex_unlock(&d->lock);
    return ok;
}

/* Builds t's subtree depth-first, left child first, on thread `worker`. */
static void build_subtree(driver *d, uint32_t worker, bvh__task root) {
    bvh__task *stack = d->stacks + (size_t)worker * STACK_MAX;
    uint32_t sp = 0;
    stack[sp++] = root;
    while (sp) {
        bvh__task t = stack[--sp];
        if (t.end - t.begin == 1) {
            make_leaf(d->tree, &t);
            continue;
        }
        if (d->team && atomic_load_explicit(&d->failed, memory_order_relaxed)) {
            return;
        }
        uint32_t mid = d->ops->split(d->ops->ctx, worker, &t);
        if (mid <= t.begin || mid >= t.end) {
            note_failure(d, &t, mid, false);
            return;
        }
        bvh__task l, r;
        link_children(d->tree, &t, mid, &l, &r);
        bool spawned = d->team && r.end - r.begin >= d->tuning.spawn_min && try_spawn(d, &r);
        if (sp + 2 > STACK_MAX) {
            note_failure(d, &t, mid, true);
            return;
        }
        if (!spawned) {
            stack[sp++] = r;
        }
        stack[sp++] = l;
    }
}

static void refit_node(driver *d, uint32_t i) {
    bvh_tree *tree = d->tree;
    bvh_node *nd = &tree->nodes[i];
    if (bvh__is_leaf(nd)) {
        aabb b = d->ops->leaf_box(d->ops->ctx, nd->child[0]);
        nd->box = aabb_union(aabb_empty(), b);
    } else {
        nd->box = aabb_union(tree->nodes[nd->child[0]].box, tree->nodes[nd->child[1]].box);
    }
}

/* Refits t's subtree: children have larger ids than their parents. */
static void refit_subtree(driver *d, const bvh__task *t) {
    uint32_t n = t->end - t->begin;
    if (n > 1) {
        for (uint32_t i = t->first_child + 2 * n - 2; i-- > t->first_child;) {
            refit_node(d, i);
        }
    }
    refit_node(d, t->node);
}

/* Phase 1 bookkeeping (thread 0): the largest pending node worth a team split. */
static void pick_team_split(driver *d) {
    d->have_cur = false;
    if (atomic_load(&d->failed) || d->n_team_nodes == BVH__TEAM_SPLITS_MAX) {
        return;
    }
    uint32_t best = UINT32_MAX, best_n = 0;
    for (uint32_t i = 0; i < d->n_frontier; ++i) {
        uint32_t n = d->frontier[i].end - d->frontier[i].begin;
        if (n >= 2 && n >= d->tuning.team_min && n > best_n) {
            best = i;
            best_n = n;
        }
    }
    if (best != UINT32_MAX) {
        d->cur = d->frontier[best];
        d->cur_idx = best;
        d->have_cur = true;
    }
}

static void team_phase(driver *d, uint32_t thread) {
    for (;;) {
        if (thread == 0) {
            pick_team_split(d);
        }
        bvh__team_barrier(d->team);
        if (!d->have_cur) {
            return;
        }
        bvh__task t = d->cur;
        uint32_t mid = d->ops->split_team(d->ops->ctx, d->team, thread, &t);
        /* Every thread has read cur and finished the split's writes. */
        bvh__team_barrier(d->team);
        if (thread != 0) {
            continue;
        }
        if (mid <= t.begin || mid >= t.end) {
            note_failure(d, &t, mid, false);
            continue;
        }
        bvh__task l, r;
        link_children(d->tree, &t, mid, &l, &r);
        d->frontier[d->cur_idx] = l;
        d->frontier[d->n_frontier++] = r;
        d->team_nodes[d->n_team_nodes++] = t.node;
    }
}

static int larger_first(const void *a, const void *b) {
    const bvh__task *x = a, *y = b;
    uint32_t nx = x->end - x->begin, ny = y->end - y->begin;
    if (nx != ny) {
        return nx < ny ? 1 : -1;
    }
    return (x->node > y->node) - (x->node < y->node);
}

static void task_phase(driver *d, uint32_t thread) {
    pthread_mutex_lock(&d->lock);
    for (;;) {
        while (d->n_queue == 0 && d->n_active > 0 && !atomic_load(&d->failed)) {
            atomic_fetch_add(&d->n_idle, 1);
            pthread_cond_wait(&d->cond, &d->lock);
            atomic_fetch_sub(&d->n_idle, 1);
        }
        if (d->n_queue == 0 || atomic_load(&d->failed)) {
            pthread_cond_broadcast(&d->cond);
            break;
        }
        bvh__task t = d->queue[--d->n_queue];
        ++d->n_active;
        pthread_mutex_unlock(&d->lock);
        build_subtree(d, thread, t);
        pthread_mutex_lock(&d->lock);
        if (--d->n_active == 0 && d->n_queue == 0) {
            pthread_cond_broadcast(&d->cond);
        }
    }
    pthread_mutex_unlock(&d->lock);
}

static void refit_phase(driver *d, uint32_t thread) {
    for (;;) {
        uint32_t i = atomic_fetch_add(&d->next_refit, 1);
        if (i >= d->n_frontier) {
            break;
        }
        refit_subtree(d, &d->frontier[i]);
    }
    bvh__team_barrier(d->team);
    if (thread == 0) {
        for (uint32_t i = d->n_team_nodes; i-- > 0;) {
            refit_node(d, d->team_nodes[i]);
        }
    }
}

static void parallel_main(void *arg, uint32_t thread) {
    driver *d = arg;
    team_phase(d, thread);
    if (thread == 0) {
        /* Largest on top of the stack, popped first. */
        qsort(d->frontier, d->n_frontier, sizeof *d->frontier, larger_first);
        for (uint32_t i = 0; i < d->n_frontier; ++i) {
            d->queue[i] = d->frontier[d->n_frontier - 1 - i];
        }
        d->n_queue = d->n_frontier;
    }
    bvh__team_barrier(d->team);
    task_phase(d, thread);
    bvh__team_barrier(d->team);
    if (!atomic_load(&d->failed) && d->ops->leaf_box) {
        refit_phase(d, thread);
    }
}

static bo_status run_parallel(driver *d, bo_error *err) {
    uint32_t n_threads = bvh__team_size(d->team);
    d->frontier = malloc(sizeof(bvh__task) * (BVH__TEAM_SPLITS_MAX + 1));
    d->team_nodes = malloc(sizeof(uint32_t) * BVH__TEAM_SPLITS_MAX);
    d->cap_queue = BVH__TEAM_SPLITS_MAX + 1 + 4 * n_threads;
    d->queue = malloc(sizeof(bvh__task) * d->cap_queue);
    bool sync = false;
    if (d->frontier && d->team_nodes && d->queue) {
        sync = pthread_mutex_init(&d->lock, NULL) == 0;
        if (sync && pthread_cond_init(&d->cond, NULL) != 0) {
            pthread_mutex_destroy(&d->lock);
            sync = false;
        }
    }
    bo_status st = BO_OK;
    if (!sync) {
        st = bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the parallel build's state");
        goto done;
    }
    d->frontier[0] = (bvh__task){0, 0, d->tree->n_prims, 0, 1};
    d->n_frontier = 1;
    bvh__team_run(d->team, parallel_main, d);
    pthread_cond_destroy(&d->cond);
    pthread_mutex_destroy(&d->lock);
done:
    free(d->queue);
    free(d->team_nodes);
    free(d->frontier);
    return st;
}

bo_status bvh__build_tree(bvh_tree *tree, const bvh__builder_ops *ops, bvh__team *team,
                          const bvh__build_tuning *tuning, bo_error *err) {
    uint32_t n = tree->n_prims;
    bool parallel = team && tuning && ops->split_team && n >= tuning->par_min;
    driver d = {0};
    d.tree = tree;
    d.ops = ops;
    d.team = parallel ? team : NULL;
    if (tuning) {
        d.tuning = *tuning;
    }
    atomic_init(&d.n_idle, 0);
    atomic_init(&d.next_refit, 0);
    atomic_init(&d.failed, false);
    d.stacks = malloc(sizeof(bvh__task) * STACK_MAX * bvh__team_size(d.team));
    if (!d.stacks) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the build stack");
    }
    tree->root = 0;
    tree->n_nodes = 2 * n - 1;
    tree->nodes[0].parent = BVH_NONE;
    bo_status st = BO_OK;
    if (parallel) {
        st = run_parallel(&d, err);
    } else {
        build_subtree(&d, 0, (bvh__task){0, 0, n, 0, 1});
        if (!atomic_load(&d.failed) && ops->leaf_box) {
            for (uint32_t i = tree->n_nodes; i-- > 0;) {
                refit_node(&d, i);
            }
        }
    }
    free(d.stacks);
    if (st == BO_OK && atomic_load(&d.failed)) {
        const bvh__task *t = &d.bad_task;
        if (d.stack_overflow) {
            return bo_error_set(err, BO_ERR_INTERNAL, "build stack overflow at depth %u", t->depth);
        }
        return bo_error_set(err, BO_ERR_INTERNAL, "builder split [%u,%u) at %u", t->begin, t->end,
                            d.bad_mid);
    }
    return st;
}

/* bvh__build_topdown's split function seen through bvh__builder_ops. */
typedef struct topdown_split {
    bvh__split_fn split;
    void *ctx;
} topdown_split;

static uint32_t topdown_split_task(void *ctx, uint32_t worker, const bvh__task *t) {
    (void)worker;
    const topdown_split *s = ctx;
    return s->split(s->ctx, t->begin, t->end, t->depth);
}

bo_status bvh__build_topdown(bvh_tree *tree, bvh__split_fn split, void *ctx, bo_error *err) {
    topdown_split s = {split, ctx};
    bvh__builder_ops ops = {&s, topdown_split_task, NULL, NULL};
    return bvh__build_tree(tree, &ops, NULL, NULL, err);
}
