/* The batch-parallel mode of the insertion optimizer (after Meister and Bittner 2018):
 * the searches of a batch's moves run on several threads against the tree as it was at
 * the batch's start, and one thread then applies them in the batch's order.
 *
 * Searching: every thread probes moves (bvh__move_probe: move, note the targets, undo)
 * on a tree equal to the batch's start. Thread 0 probes on the run's tree itself (the
 * probe leaves it bit for bit as it was), the others on their own copies, which are
 * brought up to date after each batch by copying the nodes the batch changed. Each
 * probe's result depends only on the start tree and the node, so how the moves are
 * split among threads does not matter: the result is the same for any thread count.
 *
 * Applying: in the batch's order, a move whose nodes (the root path of the node, its
 * children and sibling, the root paths of both targets) no earlier kept move of this
 * batch changed (links or box) is applied to its probed targets and judged as
 * bvh__move_node judges (undone if worse). The conflicting ones are probed again, in
 * their order, in a second round on the tree the first left (and so on); those that
 * still conflict in the last round are redone sequentially on the current tree
 * (bvh__move_node, a fresh search). Which moves conflict depends only on the
 * proposals and the order, so every round is as deterministic as the first. */
#include "optimize_endpoints_internal.h"
#include "optimize_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#define PAR_MAX_THREADS 64u
/* Moves a thread takes from the shared counter at a time. */
#define PAR_CHUNK 8u
/* The stop callback is asked every this many moves of the applying pass. */
#define PAR_STOP_MOVES 64u
/* Rounds of searches per batch: conflicting moves are searched again in parallel in
 * the next round, and sequentially in the last. */
#define PAR_ROUNDS 3u

/* One probed move. */
typedef struct proposal {
    uint32_t y1, y2;
    bool applied;  /* the move was possible */
    bool identity; /* it puts everything back where it was */
} proposal;

typedef struct par_worker {
    struct bvh__par *par;
    bvh_tree tree; /* thread 0: a view of the run's tree; others: own nodes */
    bvh__mover mv; /* heap and box log only */
    pthread_t thread;
    bool started;
} par_worker;

struct bvh__par {
    uint32_t n_threads;
    par_worker *w;
    proposal *props; /* by slot of the round's list */
    uint32_t *deferred[2]; /* the moves the next round searches again */
    /* The nodes the batch's kept moves changed (links or box), listed once each. */
    uint32_t *touched;
    uint32_t *mark; /* == stamp: listed */
    uint32_t n_touched, stamp;
    /* The hand-off of a batch to the threads. */
    pthread_mutex_t lock;
    pthread_cond_t start, done;
    bool sync_ok;
    uint64_t generation;
    uint32_t n_done;
    bool quit;
    const uint32_t *batch;
    uint32_t n_batch;
    atomic_uint next;
};

static void probe_range(par_worker *w) {
    bvh__par *par = w->par;
    for (;;) {
        uint32_t i0 = atomic_fetch_add_explicit(&par->next, PAR_CHUNK, memory_order_relaxed);
        if (i0 >= par->n_batch) {
            return;
        }
        uint32_t i1 = i0 + PAR_CHUNK < par->n_batch ? i0 + PAR_CHUNK : par->n_batch;
        for (uint32_t i = i0; i < i1; ++i) {
            proposal *pr = &par->props[i];
            (void)bvh__move_probe(&w->tree, &w->mv, par->batch[i], &pr->applied, &pr->y1,
                                  &pr->y2, &pr->identity);
        }
    }
}

static void *worker_main(void *arg) {
    par_worker *w = arg;
    bvh__par *par = w->par;
    uint64_t seen = 0;
    for (;;) {
        pthread_mutex_lock(&par->lock);
        while (par->generation == seen && !par->quit) {
            pthread_cond_wait(&par->start, &par->lock);
        }
        bool quit = par->quit;
        seen = par->generation;
        pthread_mutex_unlock(&par->lock);
        if (quit) {
            return NULL;
        }
        probe_range(w);
        pthread_mutex_lock(&par->lock);
        if (++par->n_done == par->n_threads - 1) {
            pthread_cond_signal(&par->done);
        }
        pthread_mutex_unlock(&par->lock);
    }
}

bo_status bvh__par_create(const bvh_tree *tree, uint32_t n_threads, const bvh__ep_grid *ep,
                          bvh__par **out, bo_error *err) {
    *out = NULL;
    n_threads = n_threads < 1 ? 1 : n_threads;
    if (n_threads > PAR_MAX_THREADS) {
        return bo_error_set(err, BO_ERR_LIMIT, "optimizer: %u threads (at most %u)", n_threads,
                            PAR_MAX_THREADS);
    }
    bvh__par *par = calloc(1, sizeof *par);
    if (!par) {
        return bo_error_set(err, BO_ERR_NOMEM, "optimizer: no memory for the thread pool");
    }
    const uint32_t nn = tree->n_nodes;
    par->n_threads = n_threads;
    atomic_init(&par->next, 0u);
    par->w = calloc(n_threads, sizeof *par->w);
    par->props = malloc(sizeof(proposal) * ((size_t)nn + 1));
    par->touched = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    par->mark = calloc((size_t)nn + 1, sizeof(uint32_t));
    par->deferred[0] = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    par->deferred[1] = malloc(sizeof(uint32_t) * ((size_t)nn + 1));
    par->stamp = 1;
    bo_status st = par->w && par->props && par->touched && par->mark && par->deferred[0] &&
                           par->deferred[1]
                       ? BO_OK
                       : BO_ERR_NOMEM;
    for (uint32_t t = 0; t < n_threads && st == BO_OK && par->w; ++t) {
        par_worker *w = &par->w[t];
        w->par = par;
        w->tree = *tree;
        st = bvh__mover_init(&w->mv, nn);
        w->mv.ep = ep; /* the probes search by the run's objective */
        if (st == BO_OK && t > 0) {
            w->tree.nodes = malloc(sizeof(bvh_node) * ((size_t)nn + 1));
            st = w->tree.nodes ? BO_OK : BO_ERR_NOMEM;
        }
    }
    if (st != BO_OK) {
        bvh__par_destroy(par);
        return bo_error_set(err, BO_ERR_NOMEM,
                            "optimizer: no memory for %u threads' scratch for %u nodes",
                            n_threads, nn);
    }
    for (uint32_t t = 1; t < n_threads; ++t) {
        memcpy(par->w[t].tree.nodes, tree->nodes, sizeof(bvh_node) * nn);
    }
    if (n_threads > 1) {
        par->sync_ok = pthread_mutex_init(&par->lock, NULL) == 0;
        if (par->sync_ok && pthread_cond_init(&par->start, NULL) != 0) {
            pthread_mutex_destroy(&par->lock);
            par->sync_ok = false;
        }
        if (par->sync_ok && pthread_cond_init(&par->done, NULL) != 0) {
            pthread_cond_destroy(&par->start);
            pthread_mutex_destroy(&par->lock);
            par->sync_ok = false;
        }
        if (!par->sync_ok) {
            bvh__par_destroy(par);
            return bo_error_set(err, BO_ERR_INTERNAL, "optimizer: cannot set up thread sync");
        }
        for (uint32_t t = 1; t < n_threads; ++t) {
            par->w[t].started =
                pthread_create(&par->w[t].thread, NULL, worker_main, &par->w[t]) == 0;
            if (!par->w[t].started) {
                bvh__par_destroy(par);
                return bo_error_set(err, BO_ERR_INTERNAL,
                                    "optimizer: cannot start thread %u of %u", t, n_threads);
            }
        }
    }
    *out = par;
    return BO_OK;
}

void bvh__par_destroy(bvh__par *par) {
    if (!par) {
        return;
    }
    if (par->sync_ok) {
        pthread_mutex_lock(&par->lock);
        par->quit = true;
        pthread_cond_broadcast(&par->start);
        pthread_mutex_unlock(&par->lock);
    }
    for (uint32_t t = 0; par->w && t < par->n_threads; ++t) {
        par_worker *w = &par->w[t];
        if (w->started) {
            pthread_join(w->thread, NULL);
        }
        if (t > 0) {
            free(w->tree.nodes);
        }
        bvh__mover_free(&w->mv);
    }
    if (par->sync_ok) {
        pthread_cond_destroy(&par->done);
        pthread_cond_destroy(&par->start);
        pthread_mutex_destroy(&par->lock);
    }
    free(par->w);
    free(par->deferred[1]);
    free(par->deferred[0]);
    free(par->mark);
    free(par->touched);
    free(par->props);
    free(par);
}

static inline void touch(bvh__par *par, uint32_t id) {
    if (id != BVH_NONE && par->mark[id] != par->stamp) {
        par->mark[id] = par->stamp;
        par->touched[par->n_touched++] = id;
    }
}

/* Lists what a kept move changed: the nodes it relinked and the boxes it overwrote
 * (all of which lie on the relinked nodes' root paths when the box log overflowed). */
static void touch_move(bvh__par *par, const bvh_tree *tree, const bvh__mover *mv) {
    for (uint32_t k = 0; k < mv->n_undo; ++k) {
        touch(par, mv->undo[k].node);
    }
    if (mv->n_box <= mv->cap_box) {
        for (uint32_t k = 0; k < mv->n_box; ++k) {
            touch(par, mv->box_log[k].node);
        }
        return;
    }
    for (uint32_t k = 0; k < mv->n_undo; ++k) {
        for (uint32_t i = mv->undo[k].node; i != BVH_NONE; i = tree->nodes[i].parent) {
            touch(par, i);
        }
    }
}

static bool path_touched(const bvh__par *par, const bvh_tree *tree, uint32_t id) {
    for (uint32_t i = id; i != BVH_NONE; i = tree->nodes[i].parent) {
        if (par->mark[i] == par->stamp) {
            return true;
        }
    }
    return false;
}

/* Whether the probe of node n_idx may be out of date: something it read was changed by
 * a kept move of this batch. */
static bool conflicts(const bvh__par *par, const bvh_tree *tree, uint32_t n_idx,
                      const proposal *pr) {
    const uint32_t stamp = par->stamp;
    if (!pr->applied) {
        /* A leaf stays a leaf; a node without grandparent gains one only by relinks
         * on its root path. */
        return path_touched(par, tree, n_idx);
    }
    /* The nodes the move relinks, and their boxes: an identity proposal is taken as
     * it is when these are as they were (nothing is applied, so nothing can break),
     * though an earlier move may have opened a better place elsewhere. */
    const bvh_node *n = &tree->nodes[n_idx];
    const uint32_t p = n->parent;
    /* In this order: only an unchanged n surely has a parent (n may be the root now),
     * and only an unchanged parent surely has one. */
    if (par->mark[n_idx] == stamp || par->mark[p] == stamp) {
        return true;
    }
    const bvh_node *pn = &tree->nodes[p];
    const uint32_t s = pn->child[0] == n_idx ? pn->child[1] : pn->child[0];
    if (par->mark[pn->parent] == stamp || par->mark[n->child[0]] == stamp ||
        par->mark[n->child[1]] == stamp || par->mark[s] == stamp) {
        return true;
    }
    if (path_touched(par, tree, pn->parent)) {
        return true;
    }
    if (pr->identity) {
        return false;
    }
    /* A move that relinks: every root path it reads must be as it was, so the targets
     * are where the probe found them (not inside the subtrees it moves). */
    return path_touched(par, tree, pr->y1) || path_touched(par, tree, pr->y2);
}

/* The searching pass: props[0, n) for the tree as it stands. */
static void probe_all(bvh__par *par, bvh_tree *tree, const uint32_t *batch, uint32_t n) {
    par->w[0].tree.nodes = tree->nodes;
    par->w[0].tree.root = tree->root;
    par->batch = batch;
    par->n_batch = n;
    atomic_store_explicit(&par->next, 0u, memory_order_relaxed);
    if (par->n_threads > 1) {
        pthread_mutex_lock(&par->lock);
        par->n_done = 0;
        ++par->generation;
        pthread_cond_broadcast(&par->start);
        pthread_mutex_unlock(&par->lock);
    }
    probe_range(&par->w[0]);
    if (par->n_threads > 1) {
        pthread_mutex_lock(&par->lock);
        while (par->n_done < par->n_threads - 1) {
            pthread_cond_wait(&par->done, &par->lock);
        }
        pthread_mutex_unlock(&par->lock);
    }
}

/* Brings the other threads' trees to the run's tree and starts a new touched list. */
static void sync_copies(bvh__par *par, const bvh_tree *tree) {
    for (uint32_t t = 1; t < par->n_threads; ++t) {
        bvh_node *dst = par->w[t].tree.nodes;
        for (uint32_t k = 0; k < par->n_touched; ++k) {
            dst[par->touched[k]] = tree->nodes[par->touched[k]];
        }
        par->w[t].tree.root = tree->root;
    }
    par->n_touched = 0;
    if (++par->stamp == 0) {
        memset(par->mark, 0, sizeof(uint32_t) * tree->n_nodes);
        par->stamp = 1;
    }
}

/* One round: probes list[0, n) on the tree as it stands, then applies them in order.
 * A conflicting move goes to deferred[*n_deferred] when deferred is not NULL, else it
 * is redone here. *i_stop counts the moves for the stop checks. Returns false when
 * stop() said so. */
static bool run_round(bvh__par *par, bvh_tree *tree, bvh__mover *mv, const uint32_t *list,
                      uint32_t n, uint32_t *deferred, uint32_t *n_deferred,
                      bool (*stop)(void *user), void *stop_user, uint32_t *i_stop,
                      bvh__batch_stats *stats) {
    probe_all(par, tree, list, n);
    bool go_on = true;
    for (uint32_t i = 0; i < n; ++i) {
        if (stop && ++*i_stop % PAR_STOP_MOVES == 0 && stop(stop_user)) {
            go_on = false;
            break;
        }
        const proposal *pr = &par->props[i];
        const uint32_t n_idx = list[i];
        bool applied = false, kept = false;
        double d = 0.0;
        if (conflicts(par, tree, n_idx, pr)) {
            if (deferred) {
                deferred[(*n_deferred)++] = n_idx;
                continue;
            }
            d = bvh__move_node(tree, mv, n_idx, &applied, &kept);
            ++stats->redone;
        } else if (!pr->applied) {
            continue; /* still impossible: nothing around it changed */
        } else if (pr->identity) {
            /* bvh__move_node's "changed nothing", without doing it. */
            applied = true;
            if (mv->settled) {
                mv->settled[n_idx] = bvh__objective_measure(mv->ep, &tree->nodes[n_idx].box);
            }
            if (mv->dirty) {
                bvh__dirty_add_path(mv->dirty, tree, n_idx);
            }
        } else {
            d = bvh__move_node_to(tree, mv, n_idx, pr->y1, pr->y2, &applied, &kept);
        }
        stats->tried += applied;
        if (kept) {
            stats->kept += 1;
            stats->delta += d;
            touch_move(par, tree, mv);
        }
    }
    sync_copies(par, tree);
    return go_on;
}

bool bvh__par_run_batch(bvh__par *par, bvh_tree *tree, bvh__mover *mv, const uint32_t *batch,
                        uint32_t n, bool (*stop)(void *user), void *stop_user,
                        bvh__batch_stats *stats) {
    /* The moves that conflicted are searched again, in parallel, in a further round on
     * the tree as the round before left it (in their order), and those of the last
     * round sequentially. */
    const uint32_t *list = batch;
    uint32_t i_stop = 0;
    bool go_on = true;
    for (uint32_t round = 0; go_on && n > 0; ++round) {
        uint32_t *deferred = round + 1 < PAR_ROUNDS ? par->deferred[round % 2] : NULL;
        uint32_t n_deferred = 0;
        go_on = run_round(par, tree, mv, list, n, deferred, &n_deferred, stop, stop_user,
                          &i_stop, stats);
        stats->redone += n_deferred;
        list = deferred;
        n = n_deferred;
    }
    return go_on;
}
