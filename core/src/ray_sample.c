/* ray_sample.h: the sample's rays, made once from one tree, and their price on any. */
#include "core/ray_sample.h"

#include "core/camera.h"
#include "core/raycast.h"
#include "ray_sample_internal.h"
#include "raycast_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct ray_sample {
    uint32_t n_threads;
    uint32_t n_primary, n_hits, n_shadow;
    ray *primary;   /* n_primary camera rays */
    ray *shadow;    /* n_shadow shadow rays */
    float *end_xyz; /* hits, then lights */
    float *end_weight;
    uint32_t n_end;
};

void ray_sample_config_defaults(ray_sample_config *cfg) {
    cfg->width = 320;
    cfg->height = 240;
    cfg->stride = 8;
    cfg->n_threads = 1;
}

/* The sampled pixels of an axis of n pixels: stride/2, stride/2 + stride, ...; the
 * middle one when the image is narrower than half a stride. */
static uint32_t axis_count(uint32_t n, uint32_t stride) {
    uint32_t first = stride / 2;
    return first < n ? (n - 1 - first) / stride + 1 : 1;
}

static uint32_t axis_pixel(uint32_t n, uint32_t stride, uint32_t k) {
    uint32_t first = stride / 2;
    return first < n ? first + k * stride : n / 2;
}

/* render.h's pinhole camera ray through the centre of pixel (i, j). */
static void camera_ray(const scene_camera_view *cv, uint32_t w, uint32_t h, uint32_t i, uint32_t j,
                       ray *r) {
    double sx = ((double)i + 0.5) / (double)w - 0.5;
    double sy = 0.5 - ((double)j + 0.5) / (double)h;
    double d[3], len2 = 0.0;
    for (int k = 0; k < 3; ++k) {
        d[k] = cv->direction[k] + sx * cv->right[k] + sy * cv->up[k];
        len2 += d[k] * d[k];
    }
    double inv = len2 > 0.0 ? 1.0 / sqrt(len2) : 0.0;
    for (int k = 0; k < 3; ++k) {
        r->org[k] = (float)cv->location[k];
        r->dir[k] = (float)(d[k] * inv);
    }
    r->tmin = 1e-4f;
    r->tmax = INFINITY;
}

/* The renderer's own flattened tree (ray_bvh, its default width and kernels), so that
 * the counts are those of the traversal a render runs. */
static bo_status flatten(const bvh_tree *tree, const mesh *m, uint32_t n_threads, ray_bvh **out,
                         bo_error *err) {
    ray_bvh_config rc;
    ray_bvh_config_defaults(&rc);
    rc.n_threads = n_threads < 8 ? n_threads : 8;
    return ray_bvh_create(tree, m, &rc, out, err);
}

/* Chunks of 64 rays: the sample is small, and both threads should get work. */
static ray_batch_config batch_config(uint32_t n_threads) {
    ray_batch_config bc;
    ray_batch_config_defaults(&bc);
    bc.n_threads = n_threads;
    bc.chunk_rays = 64;
    return bc;
}

/* Traces rays[0, n): nearest hits into hits (closest) or occlusion (any). The counts are
 * summed per chunk of rays in integers, so they do not depend on the threads. */
static bo_status trace_all(const ray_bvh *rb, const ray *rays, size_t n, bool any_hit,
                           ray_hit *hits, uint32_t n_threads, ray_counters *total, bo_error *err) {
    if (n == 0) {
        return BO_OK;
    }
    ray_batch_config bc = batch_config(n_threads);
    if (!any_hit) {
        return ray_bvh_intersect_batch(rb, rays, n, &bc, hits, NULL, total, err);
    }
    uint8_t *occluded = malloc(n);
    if (occluded == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for %zu shadow rays", n);
    }
    bo_status st = ray_bvh_occluded_batch(rb, rays, n, &bc, occluded, NULL, total, err);
    free(occluded);
    return st;
}

typedef struct hits_job {
    const bvh_tree *tree;
    const mesh *m;
    const ray *rays;
    ray_hit *hits;
} hits_job;

static void hits_item(void *ctx, void *stack, size_t begin, size_t end, ray_counters *total) {
    (void)stack;
    (void)total;
    const hits_job *j = ctx;
    for (size_t i = begin; i < end; ++i) {
        (void)ray_sample__nearest(j->tree, j->m, &j->rays[i], &j->hits[i]);
    }
}

/* The camera rays' nearest hits, walking the tree as it is: no flattened copy to make. */
static bo_status find_hits(const bvh_tree *tree, const mesh *m, const ray *rays, size_t n,
                           ray_hit *hits, uint32_t n_threads, bo_error *err) {
    if (n == 0) {
        return BO_OK;
    }
    ray_batch_config bc = batch_config(n_threads);
    hits_job j = {tree, m, rays, hits};
    return ray__batch_run(n, &bc, 1, 0, hits_item, &j, NULL, err);
}

static bo_status check_tree(const bvh_tree *tree, const mesh *world, bo_error *err) {
    if (bvh_n_prims(tree) != mesh_n_triangles(world)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "ray sample: the tree has %u primitives, the mesh %u triangles",
                            bvh_n_prims(tree), mesh_n_triangles(world));
    }
    return BO_OK;
}

/* The hit point's side of its triangle against the light's: shadow rays go only to
 * lights on the side the camera ray came from (the lit side, up to the normal used). */
static bool lit_side(const mesh *m, const ray *r, const ray_hit *h, const double p[3],
                     const double light[3]) {
    float v0[3], v1[3], v2[3];
    mesh_triangle(m, h->prim_idx, v0, v1, v2);
    double e1[3], e2[3], n[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)v1[k] - (double)v0[k];
        e2[k] = (double)v2[k] - (double)v0[k];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double view = 0.0, to_light = 0.0;
    for (int k = 0; k < 3; ++k) {
        view -= n[k] * (double)r->dir[k];
        to_light += n[k] * (light[k] - p[k]);
    }
    return view * to_light > 0.0;
}

/* Shadow rays and end points from the camera rays' hits. */
static bo_status make_shadow_rays(ray_sample *rs, const scene *s, const mesh *m,
                                  const ray_hit *hits, bo_error *err) {
    uint32_t n_lights = s->n_lights;
    size_t cap = (size_t)rs->n_primary * (n_lights > 0 ? n_lights : 1);
    rs->shadow = malloc(sizeof(ray) * (cap > 0 ? cap : 1));
    rs->end_xyz = malloc(sizeof(float) * 3 * ((size_t)rs->n_primary + n_lights + 1));
    rs->end_weight = malloc(sizeof(float) * ((size_t)rs->n_primary + n_lights + 1));
    double *per_light = calloc((size_t)n_lights + 1, sizeof(double));
    if (!rs->shadow || !rs->end_xyz || !rs->end_weight || !per_light) {
        free(per_light);
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate the ray sample's shadow rays");
    }
    for (uint32_t i = 0; i < rs->n_primary; ++i) {
        const ray *r = &rs->primary[i];
        const ray_hit *h = &hits[i];
        if (h->prim_idx == RAY_NO_HIT) {
            continue;
        }
        double p[3];
        for (int k = 0; k < 3; ++k) {
            p[k] = (double)r->org[k] + (double)h->t * (double)r->dir[k];
        }
        uint32_t from_here = 0;
        for (uint32_t l = 0; l < n_lights; ++l) {
            const scene_light *lt = &s->lights[l];
            if (lt->shadowless || !lit_side(m, r, h, p, lt->position)) {
                continue;
            }
            double d[3], len2 = 0.0;
            for (int k = 0; k < 3; ++k) {
                d[k] = lt->position[k] - p[k];
                len2 += d[k] * d[k];
            }
            double dist = sqrt(len2);
            if (!(dist - 1e-3 > 1e-3) || !isfinite(dist)) {
                continue; /* the light sits on the surface: no window left */
            }
            ray *sr = &rs->shadow[rs->n_shadow++];
            for (int k = 0; k < 3; ++k) {
                sr->org[k] = (float)p[k];
                sr->dir[k] = (float)(d[k] / dist);
            }
            sr->tmin = 1e-3f;
            sr->tmax = (float)(dist - 1e-3);
            ++from_here;
            per_light[l] += 1.0;
        }
        float *e = &rs->end_xyz[3 * (size_t)rs->n_end];
        for (int k = 0; k < 3; ++k) {
            e[k] = (float)p[k];
        }
        rs->end_weight[rs->n_end++] = (float)(1 + from_here);
        rs->n_hits++;
    }
    for (uint32_t l = 0; l < n_lights; ++l) {
        if (per_light[l] > 0.0) {
            float *e = &rs->end_xyz[3 * (size_t)rs->n_end];
            for (int k = 0; k < 3; ++k) {
                e[k] = (float)s->lights[l].position[k];
            }
            rs->end_weight[rs->n_end++] = (float)per_light[l];
        }
    }
    free(per_light);
    return BO_OK;
}

bo_status ray_sample_create(const scene *s, const mesh *world, const bvh_tree *tree,
                            const ray_sample_config *cfg_in, ray_sample **out, bo_error *err) {
    *out = NULL;
    ray_sample_config cfg;
    if (cfg_in) {
        cfg = *cfg_in;
    } else {
        ray_sample_config_defaults(&cfg);
    }
    if (cfg.width < 1 || cfg.height < 1 || cfg.stride < 1 || cfg.n_threads < 1) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "ray sample: width, height, stride and threads must be >= 1");
    }
    if (cfg.n_threads > 1024) {
        return bo_error_set(err, BO_ERR_LIMIT, "ray sample: %u threads (at most 1024)",
                            cfg.n_threads);
    }
    bo_status st = check_tree(tree, world, err);
    if (st != BO_OK) {
        return st;
    }
    scene_camera_view cv;
    st = scene_camera_resolve(&s->camera, &cv, err);
    if (st != BO_OK) {
        return st;
    }
    uint32_t nx = axis_count(cfg.width, cfg.stride), ny = axis_count(cfg.height, cfg.stride);
    ray_sample *rs = calloc(1, sizeof *rs);
    ray_hit *hits = NULL;
    if (rs) {
        rs->n_threads = cfg.n_threads;
        rs->n_primary = nx * ny;
        rs->primary = malloc(sizeof(ray) * rs->n_primary);
        hits = malloc(sizeof(ray_hit) * rs->n_primary);
    }
    if (!rs || !rs->primary || !hits) {
        free(hits);
        ray_sample_destroy(rs);
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate a ray sample of %u x %u rays", nx,
                            ny);
    }
    for (uint32_t y = 0; y < ny; ++y) {
        for (uint32_t x = 0; x < nx; ++x) {
            camera_ray(&cv, cfg.width, cfg.height, axis_pixel(cfg.width, cfg.stride, x),
                       axis_pixel(cfg.height, cfg.stride, y), &rs->primary[y * nx + x]);
        }
    }
    st = find_hits(tree, world, rs->primary, rs->n_primary, hits, cfg.n_threads, err);
    if (st == BO_OK) {
        st = make_shadow_rays(rs, s, world, hits, err);
    }
    free(hits);
    if (st != BO_OK) {
        ray_sample_destroy(rs);
        return st;
    }
    *out = rs;
    return BO_OK;
}

void ray_sample_destroy(ray_sample *rs) {
    if (!rs) {
        return;
    }
    free(rs->primary);
    free(rs->shadow);
    free(rs->end_xyz);
    free(rs->end_weight);
    free(rs);
}

uint32_t ray_sample_primary_count(const ray_sample *rs) {
    return rs->n_primary;
}

uint32_t ray_sample_hit_count(const ray_sample *rs) {
    return rs->n_hits;
}

uint32_t ray_sample_shadow_count(const ray_sample *rs) {
    return rs->n_shadow;
}

void ray_sample_end_points(const ray_sample *rs, const float **xyz, const float **weight,
                           uint32_t *n) {
    *xyz = rs->end_xyz;
    *weight = rs->end_weight;
    *n = rs->n_end;
}

bo_status ray_sample_cost_of_flat(const ray_sample *rs, const ray_bvh *rb,
                                  const bvh_cost_params *cp_in, uint32_t n_threads,
                                  ray_sample_cost *out, bo_error *err) {
    memset(out, 0, sizeof *out);
    bvh_cost_params cp;
    if (cp_in) {
        cp = *cp_in;
    } else {
        bvh_cost_params_defaults(&cp);
    }
    uint32_t nt = n_threads ? n_threads : rs->n_threads;
    ray_counters pc = {0, 0}, sc = {0, 0};
    ray_hit *hits = malloc(sizeof(ray_hit) * (rs->n_primary > 0 ? rs->n_primary : 1));
    bo_status st = hits != NULL
                       ? trace_all(rb, rs->primary, rs->n_primary, false, hits, nt, &pc, err)
                       : bo_error_set(err, BO_ERR_NOMEM, "out of memory for the ray sample");
    free(hits);
    if (st == BO_OK) {
        st = trace_all(rb, rs->shadow, rs->n_shadow, true, NULL, nt, &sc, err);
    }
    if (st != BO_OK) {
        return st;
    }
    out->n_primary = rs->n_primary;
    out->n_shadow = rs->n_shadow;
    out->primary_nodes = pc.node_visits;
    out->primary_tris = pc.tri_tests;
    out->shadow_nodes = sc.node_visits;
    out->shadow_tris = sc.tri_tests;
    double p = cp.ct * (double)pc.node_visits + cp.ci * (double)pc.tri_tests;
    double s = cp.ct * (double)sc.node_visits + cp.ci * (double)sc.tri_tests;
    out->primary = rs->n_primary ? p / (double)rs->n_primary : 0.0;
    out->shadow = rs->n_shadow ? s / (double)rs->n_shadow : 0.0;
    out->total = rs->n_primary ? (p + s) / (double)rs->n_primary : 0.0;
    return BO_OK;
}

bo_status ray_sample_cost_of(const ray_sample *rs, const bvh_tree *tree, const mesh *world,
                             const bvh_cost_params *cp, uint32_t n_threads, ray_sample_cost *out,
                             bo_error *err) {
    memset(out, 0, sizeof *out);
    bo_status st = check_tree(tree, world, err);
    if (st != BO_OK) {
        return st;
    }
    uint32_t nt = n_threads ? n_threads : rs->n_threads;
    ray_bvh *rb = NULL;
    st = flatten(tree, world, nt, &rb, err);
    if (st == BO_OK) {
        st = ray_sample_cost_of_flat(rs, rb, cp, nt, out, err);
    }
    ray_bvh_destroy(rb);
    return st;
}
