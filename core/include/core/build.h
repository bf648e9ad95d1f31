/* Top-down BVH builders. All of them produce one primitive per leaf (2n-1 nodes);
 * bvh_collapse (collapse.h) turns that into SAH-sized leaves afterwards. */
#ifndef CORE_BUILD_H
#define CORE_BUILD_H

#include <stdbool.h>
#include <stdint.h>

#include "core/aabb.h"
#include "core/bvh.h"
#include "core/mesh.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum bvh_builder {
    BVH_BUILDER_MEDIAN, /* spatial median of the centroid bounds, longest axis */
    BVH_BUILDER_SWEEP,  /* full-sweep SAH over all three axes */
    BVH_BUILDER_BINNED, /* binned SAH */
} bvh_builder;

typedef struct bvh_build_config {
    bvh_builder builder;
    uint32_t n_bins; /* binned SAH only; 2..256 */
    /* Threads the build runs on, the caller's included: 0 or 1 is the calling thread
     * alone, at most 64. Sweep and binned share out their work; median runs on one
     * thread. The tree is the same, bit for bit, for any count. The threads are
     * started and joined within the call; one that cannot be started is done without. */
    uint32_t n_threads;
} bvh_build_config;

/* builder = sweep, n_bins = 32, n_threads = 1. */
void bvh_build_config_defaults(bvh_build_config *cfg);

/* "median", "sweep", "binned". */
const char *bvh_builder_name(bvh_builder builder);
/* Parses a name as above; false for an unknown name. */
bool bvh_builder_parse(const char *name, bvh_builder *out);

/* Builds over n_prims boxes (copied). cfg NULL means defaults. Fails with
 * BO_ERR_INVALID_ARG for n_prims == 0 or a non-finite box, BO_ERR_LIMIT for more than
 * 64 threads. */
bo_status bvh_build(const aabb *prim_boxes, uint32_t n_prims, const bvh_build_config *cfg,
                    bvh_tree **out, bo_error *err);

/* Builds over the boxes of m's triangles; primitive i is triangle i. */
bo_status bvh_build_mesh(const mesh *m, const bvh_build_config *cfg, bvh_tree **out,
                         bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
