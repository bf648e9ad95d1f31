/* Spatial-median builder: split at the middle of the centroid bounds along their
 * longest axis; object median when that leaves one side empty. */
#include "build_internal.h"

#include <stdlib.h>

typedef struct median_ctx {
    uint32_t *idx;
    const float *centroids;
} median_ctx;

static uint32_t median_split(void *vctx, uint32_t begin, uint32_t end, uint32_t depth) {
    median_ctx *ctx = vctx;
    aabb cb = bvh__centroid_bounds(ctx->idx, begin, end, ctx->centroids);
    int axis = aabb_longest_axis(&cb);
    if (cb.max[axis] == cb.min[axis]) {
        /* Every centroid coincides: any halving is as good as another. */
        return begin + (end - begin) / 2;
    }
    if (depth >= BVH__BUILD_MAX_DEPTH) {
        return bvh__split_object_median(ctx->idx, begin, end, ctx->centroids, axis);
    }
    float plane = 0.5f * cb.min[axis] + 0.5f * cb.max[axis];
    uint32_t i = begin, j = end;
    while (i < j) {
        if (ctx->centroids[3 * (size_t)ctx->idx[i] + (size_t)axis] < plane) {
            ++i;
        } else {
            --j;
            uint32_t t = ctx->idx[i];
            ctx->idx[i] = ctx->idx[j];
            ctx->idx[j] = t;
        }
    }
    if (i == begin || i == end) {
        /* Rounding put the plane on an extreme centroid. */
        return bvh__split_object_median(ctx->idx, begin, end, ctx->centroids, axis);
    }
    return i;
}

bo_status bvh__build_median(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err) {
    (void)cfg;
    float *centroids = bvh__centroids(tree);
    if (!centroids) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate centroids");
    }
    median_ctx ctx = {tree->prim_idx, centroids};
    bo_status st = bvh__build_topdown(tree, median_split, &ctx, err);
    free(centroids);
    return st;
}
