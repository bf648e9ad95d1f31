/* Shared machinery of the top-down builders (private to core). */
#ifndef CORE_BUILD_INTERNAL_H
#define CORE_BUILD_INTERNAL_H

#include "bvh_internal.h"
#include "core/build.h"

/* The most threads a build uses (bvh_build_config.n_threads). */
#define BVH__BUILD_MAX_THREADS 64u

/* Chooses a split of the primitives in slots [begin, end) (end - begin >= 2), reorders
 * them so the left side comes first, and returns the first slot of the right side,
 * strictly inside (begin, end). `depth` is the node's depth, for the depth cap. */
typedef uint32_t (*bvh__split_fn)(void *ctx, uint32_t begin, uint32_t end, uint32_t depth);

/* Runs a top-down build over tree->prim_idx (all primitives) with one primitive per
 * leaf, on the calling thread. Boxes are left to bvh_build's final refit, so a builder
 * may fill prim_idx after the driver returns. tree must have room for 2n-1 nodes. */
bo_status bvh__build_topdown(bvh_tree *tree, bvh__split_fn split, void *ctx, bo_error *err);

/* ---- Threads (build_team.c). ---- */

/* A fixed set of threads that run one function together (the caller is thread 0) and
 * meet at barriers. NULL is a team of one: the caller alone. */
typedef struct bvh__team bvh__team;

/* Starts up to n_threads - 1 threads. A thread that cannot be started is left out, and
 * NULL (every failure, or n_threads <= 1) means the caller alone: every user of a team
 * gives the same result for any size, so a smaller team is only slower. */
bvh__team *bvh__team_create(uint32_t n_threads);
/* Stops and joins the threads. NULL-safe. */
void bvh__team_destroy(bvh__team *team);
/* Threads in the team, the caller included (1 for NULL). */
uint32_t bvh__team_size(const bvh__team *team);
/* Runs fn(arg, thread) on every thread, thread 0 on the caller, and returns when all
 * have returned. Not reentrant: fn must not call it. */
void bvh__team_run(bvh__team *team, void (*fn)(void *arg, uint32_t thread), void *arg);
/* Waits until every thread of the team has reached it; orders memory like a mutex. Only
 * from inside bvh__team_run, by every thread the same number of times. */
void bvh__team_barrier(bvh__team *team);
/* Thread `thread`'s share [*cb, *ce) of [begin, end) cut into n_parts near-equal
 * consecutive pieces, in thread order. */
void bvh__chunk(uint32_t begin, uint32_t end, uint32_t thread, uint32_t n_parts,
                uint32_t *cb /* out */, uint32_t *ce /* out */);

/* ---- The driver shared by the binned and sweep builders (build_tree.c). ---- */

/* A node still to be split: the node over slots [begin, end) at `depth`. Its subtree
 * has 2(end - begin) - 1 nodes: itself and, when it is inner, the ids from first_child
 * on (left child, right child, then the left child's descendants, then the right
 * child's). Fixing the ids by the slot counts alone gives every thread count the same
 * numbering: the serial depth-first order. */
typedef struct bvh__task {
    uint32_t node, begin, end, depth, first_child;
} bvh__task;

/* At most this many nodes are split by a whole team in one build; the rest is left to
 * one thread per subtree. */
#define BVH__TEAM_SPLITS_MAX 1024u

/* Thresholds of a parallel build. They change only how the work is shared among
 * threads, never the tree. */
typedef struct bvh__build_tuning {
    uint32_t par_min;   /* fewest primitives for which threads are started at all */
    uint32_t team_min;  /* nodes this large are split by all threads together */
    uint32_t spawn_min; /* subtrees this large may be handed to an idle thread */
} bvh__build_tuning;

/* The defaults for n_prims primitives on n_threads threads. */
void bvh__build_tuning_defaults(uint32_t n_prims, uint32_t n_threads, bvh__build_tuning *out);

/* How a builder splits nodes. split_team may be NULL (only split is used then). */
typedef struct bvh__builder_ops {
    void *ctx;
    /* Splits t on one thread (`worker` < team size names the caller's scratch), as
     * bvh__split_fn does; the driver writes the node and its children's links. */
    uint32_t (*split)(void *ctx, uint32_t worker, const bvh__task *t);
    /* The same split done by every thread of `team` at once (each calls it with its
     * thread index) with the same result on each. Every thread's writes are complete
     * once all have passed their next bvh__team_barrier. */
    uint32_t (*split_team)(void *ctx, bvh__team *team, uint32_t thread, const bvh__task *t);
    /* The box of the leaf over `slot`; NULL: the driver leaves every box unset. */
    aabb (*leaf_box)(const void *ctx, uint32_t slot);
} bvh__builder_ops;

/* Builds the tree (root 0, 2n-1 nodes) with ops, on team's threads when there are
 * several and n >= tuning->par_min, and refits every box from ops->leaf_box. The
 * result does not depend on the team's size or on the tuning. */
bo_status bvh__build_tree(bvh_tree *tree, const bvh__builder_ops *ops, bvh__team *team,
                          const bvh__build_tuning *tuning, bo_error *err);

/* What the parallel builders get besides the tree and config. */
typedef struct bvh__build_par {
    bvh__team *team; /* NULL: the calling thread alone */
    bvh__build_tuning tuning;
} bvh__build_par;

/* bvh_build with the thresholds given (NULL: defaults): for tests, which use tiny ones
 * to run the parallel paths on small inputs. */
bo_status bvh__build_tuned(const aabb *prim_boxes, uint32_t n_prims, const bvh_build_config *cfg,
                           const bvh__build_tuning *tuning, bvh_tree **out /* out */,
                           bo_error *err);

/* ---- Helpers. ---- */

/* Centroids of the primitive boxes: 3 floats per primitive. */
float *bvh__centroids(const bvh_tree *tree);

/* Bounds of the centroids of idx[begin, end). */
aabb bvh__centroid_bounds(const uint32_t *idx, uint32_t begin, uint32_t end,
                          const float *centroids);

/* Object-median split on `axis`: partial sort by centroid, split at the middle. */
uint32_t bvh__split_object_median(uint32_t *idx, uint32_t begin, uint32_t end,
                                  const float *centroids, int axis);

/* A primitive's box with its id: builders sweep and partition arrays of these so that
 * their passes read memory in order instead of gathering boxes through an index. */
typedef struct bvh__prim_ref {
    aabb box;
    uint32_t id;
} bvh__prim_ref;

static inline float bvh__ref_centroid(const bvh__prim_ref *r, int axis) {
    return 0.5f * r->box.min[axis] + 0.5f * r->box.max[axis];
}

/* bvh__alloc without the boxes: tree->prim_boxes (room for n_prims + 1) is left for the
 * caller to fill, prim_idx is 0..n_prims-1. Defined in bvh.c. */
bo_status bvh__alloc_unfilled(uint32_t n_prims, uint32_t cap_nodes, bvh_tree **out /* out */,
                              bo_error *err);

/* The builders. Median leaves the boxes to the caller's refit
 * (bvh__refit_topdown_order) and runs on one thread. Sweep and binned refit the tree
 * themselves, on par's threads. Binned works in place on prim_boxes and prim_idx and
 * leaves prim_boxes in slot order (the box of prim_idx[s] at s): the caller writes them
 * back by id. */
bo_status bvh__build_median(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err);
bo_status bvh__build_sweep(bvh_tree *tree, const bvh_build_config *cfg, const bvh__build_par *par,
                           bo_error *err);
bo_status bvh__build_binned(bvh_tree *tree, const bvh_build_config *cfg, const bvh__build_par *par,
                            bo_error *err);

#endif
