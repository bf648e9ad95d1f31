/* render_scene_create / destroy: what tracing and shading need, prepared once. */
#include "core/render.h"

#include "core/build.h"
#include "raycast_internal.h"
#include "render_internal.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

void render_config_defaults(render_config *cfg) {
    cfg->width = 320;
    cfg->height = 240;
    cfg->n_threads = 1;
    cfg->bvh_width = 4;
    cfg->cancel = NULL;
    cfg->cancel_user = NULL;
}

static double now_seconds(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A BVH (binned SAH: the fastest build, and hits do not depend on the tree) over the
 * listed world triangles of rs, prim i = tris[i]. */
static bo_status bvh_over(const render_scene *rs, const uint32_t *tris, uint32_t n,
                          const ray_bvh_config *rcfg, ray_bvh **out, bo_error *err) {
    *out = NULL;
    float *pos = malloc((size_t)n * 9 * sizeof *pos);
    uint32_t *idx = malloc((size_t)n * 3 * sizeof *idx);
    mesh *m = NULL;
    bvh_tree *tree = NULL;
    bo_status st = BO_OK;
    if (pos == NULL || idx == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for a shadow BVH");
        goto done;
    }
    for (uint32_t i = 0; i < n; ++i) {
        memcpy(pos + 9 * (size_t)i, rs->corners + 9 * (size_t)tris[i], 9 * sizeof *pos);
        for (uint32_t k = 0; k < 3; ++k) {
            idx[3 * (size_t)i + k] = 3 * i + k;
        }
    }
    st = mesh_create(pos, 3 * n, idx, n, &m, err);
    if (st == BO_OK) {
        bvh_build_config bc;
        bvh_build_config_defaults(&bc);
        bc.builder = BVH_BUILDER_BINNED;
        st = bvh_build_mesh(m, &bc, &tree, err);
    }
    if (st == BO_OK) {
        st = ray_bvh_create(tree, m, rcfg, out, err);
    }
done:
    bvh_destroy(tree);
    mesh_destroy(m);
    free(idx);
    free(pos);
    return st;
}

static bo_status prepare_shadows(render_scene *rs, const ray_bvh_config *rcfg, bo_error *err) {
    const scene *s = rs->s;
    uint32_t n_obj = s->n_objects;
    rs->objects = calloc(n_obj > 0 ? n_obj : 1, sizeof *rs->objects);
    rs->obj_tris = malloc((rs->n_tris > 0 ? rs->n_tris : 1) * sizeof *rs->obj_tris);
    if (rs->objects == NULL || rs->obj_tris == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the shadow data");
    }
    /* Counting sort of the casting triangles by object. */
    uint32_t n_cast = 0;
    for (uint32_t t = 0; t < rs->n_tris; ++t) {
        const scene_instance *in = &s->instances[rs->tri_inst[t]];
        if (!in->no_shadow) {
            rs->objects[in->object_idx].count++;
            n_cast++;
        }
    }
    uint32_t acc = 0;
    for (uint32_t o = 0; o < n_obj; ++o) {
        rs->objects[o].first = acc;
        acc += rs->objects[o].count;
        rs->objects[o].count = 0;
    }
    for (uint32_t t = 0; t < rs->n_tris; ++t) {
        const scene_instance *in = &s->instances[rs->tri_inst[t]];
        if (!in->no_shadow) {
            render__object *o = &rs->objects[in->object_idx];
            rs->obj_tris[o->first + o->count++] = t;
        }
    }
    bo_status st;
    if (n_cast == rs->n_tris) {
        rs->shadow_bvh = rs->camera_bvh;
    } else if (n_cast > 0) {
        rs->shadow_map = malloc(n_cast * sizeof *rs->shadow_map);
        if (rs->shadow_map == NULL) {
            return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the shadow map");
        }
        uint32_t k = 0;
        for (uint32_t t = 0; t < rs->n_tris; ++t) {
            if (!s->instances[rs->tri_inst[t]].no_shadow) {
                rs->shadow_map[k++] = t;
            }
        }
        st = bvh_over(rs, rs->shadow_map, n_cast, rcfg, &rs->shadow_bvh, err);
        if (st != BO_OK) {
            return st;
        }
    }
    for (uint32_t o = 0; o < n_obj; ++o) {
        render__object *ob = &rs->objects[o];
        if (ob->count == n_cast && n_cast > RENDER__OBJECT_LOOP_MAX) {
            ob->all_casters = true; /* one mesh scene: no second copy of its BVH */
        } else if (ob->count > RENDER__OBJECT_LOOP_MAX) {
            st = bvh_over(rs, rs->obj_tris + ob->first, ob->count, rcfg, &ob->bvh, err);
            if (st != BO_OK) {
                return st;
            }
        }
    }
    return BO_OK;
}

bo_status render_scene_create(const scene *s, const mesh *world, const bvh_tree *tree,
                              const render_config *cfg, render_scene **out, render_stats *stats,
                              bo_error *err) {
    double t0 = now_seconds();
    *out = NULL;
    render_config def;
    if (cfg == NULL) {
        render_config_defaults(&def);
        cfg = &def;
    }
    uint64_t n64 = scene_count_triangles(s);
    if (n64 != mesh_n_triangles(world) || n64 != bvh_n_prims(tree)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "render: the scene has %llu triangles, the world mesh %u, the tree %u",
                            (unsigned long long)n64, mesh_n_triangles(world), bvh_n_prims(tree));
    }
    render_scene *rs = calloc(1, sizeof *rs);
    if (rs == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory");
    }
    rs->s = s;
    rs->n_tris = (uint32_t)n64;
    size_t nt = rs->n_tris > 0 ? rs->n_tris : 1;
    rs->corners = malloc(nt * 9 * sizeof *rs->corners);
    rs->tri_inst = malloc(nt * sizeof *rs->tri_inst);
    rs->tri_local = malloc(nt * sizeof *rs->tri_local);
    rs->inv = malloc((s->n_instances > 0 ? s->n_instances : 1) * sizeof *rs->inv);
    bo_status st = BO_OK;
    if (rs->corners == NULL || rs->tri_inst == NULL || rs->tri_local == NULL || rs->inv == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for %u triangles", rs->n_tris);
        goto fail;
    }
    /* Far from the origin, everything is moved by -base as it is copied (render_rebase.c). */
    const double *base = render__rebase_point(world, rs->base) ? rs->base : NULL;
    uint32_t t = 0;
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        if (!mat4_invert(&s->instances[i].transform, &rs->inv[i])) {
            st = bo_error_set(err, BO_ERR_INVALID_ARG,
                              "render: the transform of instance %u cannot be inverted", i);
            goto fail;
        }
        uint32_t n = s->meshes[s->instances[i].mesh_idx].n_triangles;
        for (uint32_t k = 0; k < n; ++k, ++t) {
            rs->tri_inst[t] = i;
            rs->tri_local[t] = k;
            float *c = rs->corners + 9 * (size_t)t;
            mesh_triangle(world, t, c, c + 3, c + 6);
            if (base != NULL) {
                render__rebase_corners(c, base);
            }
        }
    }
    ray_bvh_config rcfg;
    ray_bvh_config_defaults(&rcfg);
    rcfg.width = cfg->bvh_width;
    st = ray__bvh_create_moved(tree, world, base, &rcfg, &rs->camera_bvh, err);
    if (st != BO_OK) {
        goto fail;
    }
    for (uint32_t l = 0; l < s->n_lights; ++l) {
        if (!s->lights[l].shadowless) {
            rs->shadows = true;
        }
    }
    if (rs->shadows) {
        st = prepare_shadows(rs, &rcfg, err);
        if (st != BO_OK) {
            goto fail;
        }
    }
    if (stats != NULL) {
        stats->prepare_seconds = now_seconds() - t0;
    }
    *out = rs;
    return BO_OK;
fail:
    render_scene_destroy(rs);
    return st;
}

void render_scene_destroy(render_scene *rs) {
    if (rs == NULL) {
        return;
    }
    if (rs->objects != NULL) {
        for (uint32_t o = 0; o < rs->s->n_objects; ++o) {
            ray_bvh_destroy(rs->objects[o].bvh);
        }
    }
    if (rs->shadow_bvh != rs->camera_bvh) {
        ray_bvh_destroy(rs->shadow_bvh);
    }
    ray_bvh_destroy(rs->camera_bvh);
    free(rs->objects);
    free(rs->obj_tris);
    free(rs->shadow_map);
    free(rs->inv);
    free(rs->tri_local);
    free(rs->tri_inst);
    free(rs->corners);
    free(rs);
}
