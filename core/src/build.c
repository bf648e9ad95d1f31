/* bvh_build: input checks, the primitive boxes, the builders' threads and dispatch to a
 * builder. */
#include "build_internal.h"

#include <stdlib.h>
#include <string.h>

void bvh_build_config_defaults(bvh_build_config *cfg) {
    cfg->builder = BVH_BUILDER_SWEEP;
    cfg->n_bins = 32;
    cfg->n_threads = 1;
}

static const char *const builder_names[] = {"median", "sweep", "binned"};

const char *bvh_builder_name(bvh_builder builder) {
    if ((unsigned)builder > BVH_BUILDER_BINNED) {
        return "unknown";
    }
    return builder_names[builder];
}

bool bvh_builder_parse(const char *name, bvh_builder *out) {
    for (unsigned i = 0; i <= BVH_BUILDER_BINNED; ++i) {
        if (name && strcmp(name, builder_names[i]) == 0) {
            *out = (bvh_builder)i;
            return true;
        }
    }
    return false;
}

/* Where the primitive boxes come from: an array, or a mesh's triangles. */
typedef struct box_source {
    const aabb *boxes; /* NULL: the triangles of m */
    const mesh *m;
} box_source;

static bo_status check_config(uint32_t n_prims, const bvh_build_config *cfg, bo_error *err) {
    if (n_prims == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "cannot build a BVH over zero primitives");
    }
    if (n_prims > (UINT32_MAX - 1) / 2) {
        return bo_error_set(err, BO_ERR_LIMIT, "%u primitives exceed the BVH's node ids",
                            n_prims);
    }
    if (cfg->builder == BVH_BUILDER_BINNED && (cfg->n_bins < 2 || cfg->n_bins > 256)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "bin count %u is outside 2..256",
                            cfg->n_bins);
    }
    if (cfg->n_threads > BVH__BUILD_MAX_THREADS) {
        return bo_error_set(err, BO_ERR_LIMIT, "build: %u threads (at most %u)", cfg->n_threads,
                            BVH__BUILD_MAX_THREADS);
    }
    return BO_OK;
}

/* Copying, computing and checking the primitive boxes, by slices on a team: for large
 * meshes these passes (and the first touch of the tree's pages they do) would
 * otherwise be a serial part of the build. */
typedef struct box_job {
    const box_source *src;
    aabb *dst;         /* NULL: check src->boxes only */
    const aabb *check; /* the boxes to check, NULL: none */
    uint32_t n, n_parts;
    uint32_t first_bad[BVH__BUILD_MAX_THREADS]; /* by thread; UINT32_MAX: none */
} box_job;

static void box_job_part(void *arg, uint32_t thread) {
    box_job *job = arg;
    uint32_t cb, ce;
    bvh__chunk(0, job->n, thread, job->n_parts, &cb, &ce);
    if (job->dst && job->src->boxes) {
        memcpy(job->dst + cb, job->src->boxes + cb, sizeof(aabb) * (ce - cb));
    } else if (job->dst) {
        for (uint32_t t = cb; t < ce; ++t) {
            job->dst[t] = mesh_triangle_bounds(job->src->m, t);
        }
    }
    job->first_bad[thread] = UINT32_MAX;
    for (uint32_t i = cb; job->check && i < ce; ++i) {
        if (!aabb_is_finite(&job->check[i]) || aabb_is_empty(&job->check[i])) {
            job->first_bad[thread] = i;
            break;
        }
    }
}

/* Writes src's boxes by id to dst (when not NULL) and checks `check` (when not NULL):
 * the first bad box is an error, as in a serial loop. */
static bo_status run_box_job(bvh__team *team, const box_source *src, aabb *dst, const aabb *check,
                             uint32_t n, bo_error *err) {
    box_job job;
    job.src = src;
    job.dst = dst;
    job.check = check;
    job.n = n;
    job.n_parts = bvh__team_size(team);
    bvh__team_run(team, box_job_part, &job);
    for (uint32_t t = 0; check && t < job.n_parts; ++t) {
        if (job.first_bad[t] != UINT32_MAX) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "primitive %u has an empty or non-finite box", job.first_bad[t]);
        }
    }
    return BO_OK;
}

/* Runs the configured builder on a tree whose prim_boxes hold src's boxes and leaves
 * its boxes refitted. */
static bo_status run_builder(bvh_tree *tree, const bvh_build_config *cfg, const box_source *src,
                             const bvh__build_par *par, bo_error *err) {
    bo_status st;
    switch (cfg->builder) {
        case BVH_BUILDER_MEDIAN:
            st = bvh__build_median(tree, cfg, err);
            if (st == BO_OK) {
                bvh__refit_topdown_order(tree);
            }
            return st;
        case BVH_BUILDER_SWEEP:
            return bvh__build_sweep(tree, cfg, par, err);
        case BVH_BUILDER_BINNED:
            /* It refits from its slot-ordered boxes; put them back by id. */
            st = bvh__build_binned(tree, cfg, par, err);
            if (st == BO_OK) {
                st = run_box_job(par->team, src, tree->prim_boxes, NULL, tree->n_prims, err);
            }
            return st;
        default:
            return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown builder %d",
                                (int)cfg->builder);
    }
}

/* The build over src's n boxes, shared by bvh_build and bvh_build_mesh. */
static bo_status build_from(const box_source *src, uint32_t n, const bvh_build_config *cfg,
                            const bvh__build_tuning *tuning, bvh_tree **out, bo_error *err) {
    bvh_build_config defaults;
    if (!cfg) {
        bvh_build_config_defaults(&defaults);
        cfg = &defaults;
    }
    bo_status st = check_config(n, cfg, err);
    if (st != BO_OK) {
        return st;
    }
    bvh__build_par par;
    bvh__build_tuning_defaults(n, cfg->n_threads, &par.tuning);
    if (tuning) {
        par.tuning = *tuning;
    }
    par.team =
        cfg->n_threads > 1 && n >= par.tuning.par_min ? bvh__team_create(cfg->n_threads) : NULL;
    bvh_tree *tree = NULL;
    if (src->boxes) {
        st = run_box_job(par.team, src, NULL, src->boxes, n, err);
    }
    if (st == BO_OK) {
        /* The boxes go straight into the tree: no temporary array to fill, copy and
         * free. */
        st = bvh__alloc_unfilled(n, 2 * n - 1, &tree, err);
    }
    if (st == BO_OK) {
        st = run_box_job(par.team, src, tree->prim_boxes, src->boxes ? NULL : tree->prim_boxes, n,
                         err);
    }
    if (st == BO_OK) {
        st = run_builder(tree, cfg, src, &par, err);
    }
    bvh__team_destroy(par.team);
    if (st != BO_OK) {
        bvh_destroy(tree);
        return st;
    }
    *out = tree;
    return BO_OK;
}

bo_status bvh__build_tuned(const aabb *prim_boxes, uint32_t n_prims, const bvh_build_config *cfg,
                           const bvh__build_tuning *tuning, bvh_tree **out, bo_error *err) {
    *out = NULL;
    box_source src = {prim_boxes, NULL};
    return build_from(&src, n_prims, cfg, tuning, out, err);
}

bo_status bvh_build(const aabb *prim_boxes, uint32_t n_prims, const bvh_build_config *cfg,
                    bvh_tree **out, bo_error *err) {
    return bvh__build_tuned(prim_boxes, n_prims, cfg, NULL, out, err);
}

bo_status bvh_build_mesh(const mesh *m, const bvh_build_config *cfg, bvh_tree **out,
                         bo_error *err) {
    *out = NULL;
    uint32_t n = mesh_n_triangles(m);
    if (n == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "cannot build a BVH over an empty mesh");
    }
    box_source src = {NULL, m};
    return build_from(&src, n, cfg, NULL, out, err);
}

float *bvh__centroids(const bvh_tree *tree) {
    float *c = malloc(sizeof(float) * 3 * ((size_t)tree->n_prims + 1));
    if (c) {
        for (uint32_t i = 0; i < tree->n_prims; ++i) {
            aabb_centroid(&tree->prim_boxes[i], c + 3 * (size_t)i);
        }
    }
    return c;
}

aabb bvh__centroid_bounds(const uint32_t *idx, uint32_t begin, uint32_t end,
                          const float *centroids) {
    aabb b = aabb_empty();
    for (uint32_t i = begin; i < end; ++i) {
        aabb_grow_point(&b, centroids + 3 * (size_t)idx[i]);
    }
    return b;
}
