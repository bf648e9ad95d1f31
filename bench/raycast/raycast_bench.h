/* raycast_bench's shared types: its options, trees, methods and results, so that the
 * JSON report (raycast_bench_json.c) lives apart from the measuring (raycast_bench.c). */
#ifndef BENCH_RAYCAST_BENCH_H
#define BENCH_RAYCAST_BENCH_H

#include "bench_judge.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/mesh.h"
#include "core/optimize.h"
#include "core/raycast.h"

#include <stddef.h>
#include <stdint.h>

#define MAX_RUNS    15
#define MAX_THREADS 8
#define MAX_WIDTHS  4
#define MAX_METHODS (4 * MAX_WIDTHS + 6)

typedef struct opts {
    const char *path;
    uint32_t width, height, runs;
    uint32_t threads[MAX_THREADS], n_threads;
    double optimize_seconds;
    int embree_medium, embree_high;        /* --embree-quality: which scenes to build */
    int embree_coherent;                   /* BENCH_EMBREE_COHERENT for the packet calls */
    int embree_groups;                     /* 1: 8x1, 2: 4x2, 3: both */
    int no_embree;                         /* --no-embree: ours only */
    uint32_t widths[MAX_WIDTHS], n_widths; /* --widths / --node-width */
    bvh_builder start;         /* --start: the tree the optimizer starts from (default sweep) */
    ray_isa isa;               /* --isa: the cap on the 8-wide kernels' instruction set */
    bench_objective objective; /* --objective (default sah) */
    uint32_t sample_stride;    /* --sample-stride (default 8) */
} opts;

/* Our trees, and each flattened at every accepted width: rb[w][0] sweep, rb[w][1]
 * optimized, for widths[w]. */
typedef struct trees {
    bvh_tree *sweep, *opt;
    uint32_t widths[MAX_WIDTHS], n_widths;
    ray_bvh *rb[MAX_WIDTHS][2];
    uint32_t skipped[MAX_WIDTHS], n_skipped;
    char skip_msg[MAX_WIDTHS][BO_ERROR_MESSAGE_MAX];
    double build_s, optimize_s, cost_sweep, cost_opt;
    bvh_collapse_config cc; /* the leaf collapse of both trees and of every checkpoint */
    bench_judge *judge;     /* the ray sample and the checkpoint hook */
    bvh_trace *trace;
    bvh_optimize_result ores;
    bench_judge_report rep;
} trees;

/* One method: ours (a tree at a width) or Embree (a build quality, 1 or 8 rays a call). */
typedef struct method {
    char name[32];
    int embree;       /* 0: ours */
    uint32_t w, tree; /* ours: trees.rb[w][tree] */
    int pkt;          /* ours: traced in packets of 8 (core/raycast_packet.h) */
    int high, packet; /* Embree: scene, 1 or 8 */
    int flags;        /* Embree packets: BENCH_EMBREE_* */
} method;

typedef struct agreement {
    size_t hit_mismatch; /* against ours_sweep at the first width: hit/miss differs */
    size_t prim_mismatch;
    size_t t_mismatch; /* both hit the same triangle, |dt| > 1e-4 t */
    size_t occ_mismatch;
    size_t bitwise_diff; /* hit records not bit-identical */
} agreement;

typedef struct results {
    size_t n_primary, n_shadow, n_hits;
    double mrays[MAX_METHODS][MAX_THREADS][2];
    agreement agree[MAX_METHODS];
    ray_counters cnt[MAX_WIDTHS][2][2]; /* [width][tree][primary, shadow] */
    double embree_build_s[2];
    /* Every run's seconds, in run order (the medians sort their own copy): for paired
     * comparisons of two methods within a run, which cancels much of a busy machine's
     * drift. */
    double run_s[MAX_METHODS][MAX_THREADS][2][MAX_RUNS];
} results;

/* Prints the run's JSON object on stdout. */
void raycast_bench_print_json(const opts *o, const mesh *m, const trees *t, const method *ms,
                              uint32_t n_methods, const results *r);

#endif
