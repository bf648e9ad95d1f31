/* Full-sweep SAH builder: at every node, every split position between consecutive
 * centroids on each of the three axes is evaluated exactly.
 *
 * The primitives are sorted by centroid once per axis (radix sort, ties by id) into
 * three arrays of (box, id) records, and each split partitions the other two arrays
 * stably, so every node costs O(n) sequential work and the build O(n log n). */
#include "build_internal.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

typedef struct sweep_ctx {
    bvh__prim_ref *order[3];
    bvh__prim_ref *scratch;
    uint8_t *left_side; /* by primitive id */
    double *right_area;
} sweep_ctx;

/* Stable LSD radix sort of 0..n-1 by key, 11 bits per pass (three passes). */
static bo_status radix_sort_ids(const uint32_t *keys_in, uint32_t n, uint32_t *ids_out,
                                bo_error *err) {
    uint32_t *keys = malloc(sizeof(uint32_t) * 2 * ((size_t)n + 1));
    uint32_t *ids = malloc(sizeof(uint32_t) * ((size_t)n + 1));
    uint32_t *count = malloc(sizeof(uint32_t) * 2048);
    if (!keys || !ids || !count) {
        free(keys);
        free(ids);
        free(count);
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the sweep builder's sort");
    }
    uint32_t *ka = keys, *kb = keys + n + 1;
    uint32_t *ia = ids_out, *ib = ids;
    memcpy(ka, keys_in, sizeof(uint32_t) * n);
    for (uint32_t i = 0; i < n; ++i) {
        ia[i] = i;
    }
    for (int shift = 0; shift < 32; shift += 11) {
        memset(count, 0, sizeof(uint32_t) * 2048);
        for (uint32_t i = 0; i < n; ++i) {
            ++count[(ka[i] >> shift) & 2047u];
        }
        uint32_t sum = 0;
        for (uint32_t b = 0; b < 2048; ++b) {
            uint32_t c = count[b];
            count[b] = sum;
            sum += c;
        }
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t pos = count[(ka[i] >> shift) & 2047u]++;
            kb[pos] = ka[i];
            ib[pos] = ia[i];
        }
        uint32_t *t = ka;
        ka = kb;
        kb = t;
        t = ia;
        ia = ib;
        ib = t;
    }
    if (ia != ids_out) {
        memcpy(ids_out, ia, sizeof(uint32_t) * n);
    }
    free(keys);
    free(ids);
    free(count);
    return BO_OK;
}

/* Moves the records marked left to the front of order[begin, end), keeping order. */
static void stable_partition(sweep_ctx *ctx, bvh__prim_ref *order, uint32_t begin,
                             uint32_t end) {
    uint32_t w = begin, r = 0;
    for (uint32_t i = begin; i < end; ++i) {
        if (ctx->left_side[order[i].id]) {
            order[w++] = order[i];
        } else {
            ctx->scratch[r++] = order[i];
        }
    }
    memcpy(order + w, ctx->scratch, sizeof(bvh__prim_ref) * r);
}

/* right_area[i] = half area of the boxes of ord[i, end), for i in (begin, end). */
static void sweep_right_areas(const bvh__prim_ref *ord, uint32_t begin, uint32_t end,
                              double *right_area) {
    float x0 = FLT_MAX, y0 = FLT_MAX, z0 = FLT_MAX;
    float x1 = -FLT_MAX, y1 = -FLT_MAX, z1 = -FLT_MAX;
    for (uint32_t i = end - 1; i > begin; --i) {
        const aabb *b = &ord[i].box;
        x0 = b->min[0] < x0 ? b->min[0] : x0;
        y0 = b->min[1] < y0 ? b->min[1] : y0;
        z0 = b->min[2] < z0 ? b->min[2] : z0;
        x1 = b->max[0] > x1 ? b->max[0] : x1;
        y1 = b->max[1] > y1 ? b->max[1] : y1;
        z1 = b->max[2] > z1 ? b->max[2] : z1;
        double dx = (double)x1 - (double)x0, dy = (double)y1 - (double)y0;
        double dz = (double)z1 - (double)z0;
        right_area[i] = dx * dy + dy * dz + dz * dx;
    }
}

static uint32_t sweep_split(void *vctx, uint32_t begin, uint32_t end, uint32_t depth) {
    sweep_ctx *ctx = vctx;
    uint32_t n = end - begin;
    double extent[3];
    int longest = 0;
    for (int a = 0; a < 3; ++a) {
        extent[a] = (double)bvh__ref_centroid(&ctx->order[a][end - 1], a) -
                    (double)bvh__ref_centroid(&ctx->order[a][begin], a);
        if (extent[a] > extent[longest]) {
            longest = a;
        }
    }
    int best_axis = -1;
    uint32_t best_pos = begin + n / 2;
    if (extent[longest] > 0.0 && depth < BVH__BUILD_MAX_DEPTH) {
        double best_cost = 0.0;
        uint32_t best_balance = UINT32_MAX;
        double *right_area = ctx->right_area;
        for (int a = 0; a < 3; ++a) {
            if (extent[a] == 0.0) {
                continue; /* the order along a flat axis is only the id order */
            }
            const bvh__prim_ref *ord = ctx->order[a];
            sweep_right_areas(ord, begin, end, right_area);
            /* Left to right; the accumulator lives in scalars so that it stays in
             * registers (an aabb struct was spilled to the stack every step). */
            float x0 = FLT_MAX, y0 = FLT_MAX, z0 = FLT_MAX;
            float x1 = -FLT_MAX, y1 = -FLT_MAX, z1 = -FLT_MAX;
            for (uint32_t i = begin + 1; i < end; ++i) {
                const aabb *b = &ord[i - 1].box;
                x0 = b->min[0] < x0 ? b->min[0] : x0;
                y0 = b->min[1] < y0 ? b->min[1] : y0;
                z0 = b->min[2] < z0 ? b->min[2] : z0;
                x1 = b->max[0] > x1 ? b->max[0] : x1;
                y1 = b->max[1] > y1 ? b->max[1] : y1;
                z1 = b->max[2] > z1 ? b->max[2] : z1;
                double dx = (double)x1 - (double)x0, dy = (double)y1 - (double)y0;
                double dz = (double)z1 - (double)z0;
                double cost = (dx * dy + dy * dz + dz * dx) * (double)(i - begin) +
                              right_area[i] * (double)(end - i);
                if (best_axis < 0 || cost <= best_cost) {
                    uint32_t left = i - begin;
                    uint32_t balance = left > n / 2 ? left - n / 2 : n / 2 - left;
                    if (best_axis < 0 || cost < best_cost || balance < best_balance) {
                        best_cost = cost;
                        best_axis = a;
                        best_pos = i;
                        best_balance = balance;
                    }
                }
            }
        }
    }
    if (best_axis < 0) {
        /* Coincident centroids or the depth cap: object median on the longest axis,
         * which the sorted order gives for free. */
        best_axis = longest;
        best_pos = begin + n / 2;
    }
    const bvh__prim_ref *ord = ctx->order[best_axis];
    for (uint32_t i = begin; i < end; ++i) {
        ctx->left_side[ord[i].id] = i < best_pos;
    }
    for (int a = 0; a < 3; ++a) {
        if (a != best_axis) {
            stable_partition(ctx, ctx->order[a], begin, end);
        }
    }
    return best_pos;
}

bo_status bvh__build_sweep(bvh_tree *tree, const bvh_build_config *cfg, bo_error *err) {
    (void)cfg;
    uint32_t n = tree->n_prims;
    bo_status st = BO_OK;
    sweep_ctx ctx = {0};
    uint32_t *keys = malloc(sizeof(uint32_t) * ((size_t)n + 1));
    uint32_t *sorted = malloc(sizeof(uint32_t) * ((size_t)n + 1));
    for (int a = 0; a < 3; ++a) {
        ctx.order[a] = malloc(sizeof(bvh__prim_ref) * ((size_t)n + 1));
    }
    ctx.scratch = malloc(sizeof(bvh__prim_ref) * ((size_t)n + 1));
    ctx.left_side = malloc((size_t)n + 1);
    ctx.right_area = malloc(sizeof(double) * ((size_t)n + 1));
    if (!keys || !sorted || !ctx.order[0] || !ctx.order[1] || !ctx.order[2] || !ctx.scratch ||
        !ctx.left_side || !ctx.right_area) {
        st = bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the sweep builder's state");
        goto done;
    }
    for (int a = 0; a < 3; ++a) {
        for (uint32_t i = 0; i < n; ++i) {
            const aabb *b = &tree->prim_boxes[i];
            keys[i] = bvh__float_key(0.5f * b->min[a] + 0.5f * b->max[a]);
        }
        st = radix_sort_ids(keys, n, sorted, err);
        if (st != BO_OK) {
            goto done;
        }
        for (uint32_t i = 0; i < n; ++i) {
            ctx.order[a][i].box = tree->prim_boxes[sorted[i]];
            ctx.order[a][i].id = sorted[i];
        }
    }
    st = bvh__build_topdown(tree, sweep_split, &ctx, err);
    if (st == BO_OK) {
        /* Every single-primitive range holds the same record in all three arrays. */
        for (uint32_t i = 0; i < n; ++i) {
            tree->prim_idx[i] = ctx.order[0][i].id;
        }
    }
done:
    free(ctx.right_area);
    free(ctx.left_side);
    free(ctx.scratch);
    for (int a = 0; a < 3; ++a) {
        free(ctx.order[a]);
    }
    free(sorted);
    free(keys);
    return st;
}
