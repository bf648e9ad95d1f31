/* render_scene_create / destroy: what tracing and shading need, prepared once. */
#include "core/render.h"

#include "raycast_internal.h"
#include "render_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

void render_config_defaults(render_config *cfg) {
    cfg->width = 320;
    cfg->height = 240;
    cfg->n_threads = 1;
    cfg->bvh_width = 8;
    cfg->intersect = RENDER_INTERSECT_WATERTIGHT;
    cfg->povray_cache_order = false;
    cfg->cancel = NULL;
    cfg->cancel_user = NULL;
}

static double now_seconds(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The number of triangles of instance i. */
static uint32_t instance_tris(const scene *s, uint32_t i) {
    return s->meshes[s->instances[i].mesh_idx].n_triangles;
}

/* Shadow rays go through the camera tree, keyed (ray_bvh_set_keys): a caster's key is
 * its object's rank in the order the tree's leaves first reach the objects, so that the
 * keys of one object, and of neighbouring objects, lie together in the tree and a
 * keyed query skips the rest; a triangle of a no_shadow instance has NO_KEY, outside
 * every query's range. One pass over the triangles instead of a BVH build per object
 * and one over the casters (the preparation cost more than the rays, issue 12). */
#define NO_KEY UINT32_MAX

/* Keys the camera tree for the shadow queries: each casting object's key is its rank in
 * the order the tree's slots first reach it. */
static bo_status key_casters(render_scene *rs, bo_error *err) {
    const scene *s = rs->s;
    uint32_t *prim_key = malloc((rs->n_tris > 0 ? rs->n_tris : 1) * sizeof *prim_key);
    if (prim_key == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the shadow keys");
    }
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_instance *in = &s->instances[i];
        for (uint32_t t = rs->inst_first[i]; t < rs->inst_first[i + 1]; ++t) {
            prim_key[t] = in->no_shadow ? NO_KEY : in->object_idx; /* ranked below */
        }
    }
    rs->n_shadow_keys = 0;
    const ray_bvh *rb = rs->camera_bvh;
    for (uint32_t k = 0; k < rb->n_tris; ++k) {
        uint32_t o = prim_key[rb->tris[k].prim_idx];
        if (o != NO_KEY && rs->objects[o].key == NO_KEY) {
            rs->objects[o].key = rs->n_shadow_keys++;
        }
    }
    for (uint32_t t = 0; t < rs->n_tris; ++t) {
        prim_key[t] = prim_key[t] == NO_KEY ? NO_KEY : rs->objects[prim_key[t]].key;
    }
    bo_status st = ray_bvh_set_keys(rs->camera_bvh, prim_key, err);
    free(prim_key);
    return st;
}

static bo_status prepare_shadows(render_scene *rs, bo_error *err) {
    const scene *s = rs->s;
    uint32_t n_obj = s->n_objects;
    rs->objects = calloc(n_obj > 0 ? n_obj : 1, sizeof *rs->objects);
    if (rs->objects == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the shadow data");
    }
    /* Counting sort of the casting triangles by object, instance by instance. */
    uint32_t n_cast = 0;
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_instance *in = &s->instances[i];
        if (!in->no_shadow) {
            rs->objects[in->object_idx].count += instance_tris(s, i);
            n_cast += instance_tris(s, i);
        }
    }
    /* Objects small enough for a loop keep a list of their triangles. */
    uint32_t acc = 0, n_casting = 0, last_casting = 0;
    for (uint32_t o = 0; o < n_obj; ++o) {
        render__object *ob = &rs->objects[o];
        if (ob->count > 0) {
            ++n_casting;
            last_casting = o;
        }
        ob->looped = ob->count <= RENDER__OBJECT_LOOP_MAX;
        ob->first = acc;
        acc += ob->looped ? ob->count : 0;
        ob->count = 0;
        ob->key = NO_KEY;
    }
    rs->obj_tris = malloc((acc > 0 ? acc : 1) * sizeof *rs->obj_tris);
    if (rs->obj_tris == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the shadow data");
    }
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_instance *in = &s->instances[i];
        render__object *o = &rs->objects[in->object_idx];
        if (!in->no_shadow && o->looped) {
            for (uint32_t t = rs->inst_first[i]; t < rs->inst_first[i + 1]; ++t) {
                rs->obj_tris[o->first + o->count++] = t;
            }
        }
    }
    rs->casters_keyed = n_cast < rs->n_tris;
    if (!rs->casters_keyed && n_casting == 1) {
        /* Every triangle casts, for one object: no query needs keys. */
        rs->objects[last_casting].key = 0;
        rs->n_shadow_keys = 1;
        return BO_OK;
    }
    return n_cast > 0 ? key_casters(rs, err) : BO_OK;
}

/* tri_slot from the flattened camera tree: degenerate triangles have no slot. */
static bo_status map_slots(render_scene *rs, bo_error *err) {
    rs->tri_slot = malloc((rs->n_tris > 0 ? rs->n_tris : 1) * sizeof *rs->tri_slot);
    if (rs->tri_slot == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for %u triangles",
                            rs->n_tris);
    }
    for (uint32_t t = 0; t < rs->n_tris; ++t) {
        rs->tri_slot[t] = RENDER__NO_SLOT;
    }
    const ray_bvh *rb = rs->camera_bvh;
    for (uint32_t k = 0; k < rb->n_tris; ++k) {
        rs->tri_slot[rb->tris[k].prim_idx] = k;
    }
    return BO_OK;
}

/* An object's world box as POV-Ray keeps it (rule 3.6.4): a mesh's box over its faces'
 * leaf boxes, taken through the transform by its 8 corners; a plain triangle's corners
 * padded by 1e-10 (Triangle::Compute_BBox). Stored as float(min), float(max - min). */
static pov_box object_box(const render_scene *rs, uint32_t ii) {
    const scene_instance *in = &rs->s->instances[ii];
    const scene_mesh *m = &rs->s->meshes[in->mesh_idx];
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    pov_box out;
    if (m->positions_f64 != NULL) {
        for (int c = 0; c < 3; ++c) {
            for (int k = 0; k < 3; ++k) {
                lo[k] = fmin(lo[k], m->positions_f64[3 * c + k] - 1e-10);
                hi[k] = fmax(hi[k], m->positions_f64[3 * c + k] + 1e-10);
            }
        }
    } else {
        const pov_tri *recs = rs->pov + rs->pov_first[in->mesh_idx];
        for (uint32_t t = 0; t < m->n_triangles; ++t) {
            pov_box b;
            core__pov_tri_leaf_box(&recs[t], b.ll, b.len);
            for (int k = 0; k < 3; ++k) {
                lo[k] = fmin(lo[k], (double)b.ll[k]);
                hi[k] = fmax(hi[k], (double)b.ll[k] + (double)b.len[k]);
            }
        }
        if (!rs->inv_identity[ii]) {
            /* Recompute_BBox: the 8 corners of the float box, through the transform. */
            double c0[3], c1[3], tlo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL};
            double thi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
            for (int k = 0; k < 3; ++k) {
                c0[k] = (double)(float)lo[k];
                c1[k] = c0[k] + (double)(float)(hi[k] - lo[k]);
            }
            for (int corner = 0; corner < 8; ++corner) {
                double p[3] = {corner & 1 ? c1[0] : c0[0], corner & 2 ? c1[1] : c0[1],
                               corner & 4 ? c1[2] : c0[2]};
                double w[3];
                mat4_apply_point(&in->transform, p, w);
                for (int k = 0; k < 3; ++k) {
                    tlo[k] = fmin(tlo[k], w[k]);
                    thi[k] = fmax(thi[k], w[k]);
                }
            }
            memcpy(lo, tlo, sizeof lo);
            memcpy(hi, thi, sizeof hi);
        }
    }
    for (int k = 0; k < 3; ++k) {
        out.ll[k] = (float)lo[k];
        out.len[k] = (float)(hi[k] - lo[k]);
    }
    return out;
}

/* POV-Ray's scene-level tree over the objects (one per instance: unions are split),
 * built when the objects and lights number at least Bounding_Threshold (3). An object
 * is infinite when its box's float volume exceeds 2e10. */
static bo_status prepare_povray_scene_tree(render_scene *rs, bo_error *err) {
    const scene *s = rs->s;
    uint32_t n = s->n_instances;
    if (n == 0 || (uint64_t)n + s->n_lights < 3) {
        return BO_OK;
    }
    rs->pov_obj_box = malloc((size_t)n * sizeof *rs->pov_obj_box);
    rs->pov_obj_infinite = malloc((size_t)n * sizeof *rs->pov_obj_infinite);
    rs->pov_obj_up = malloc((size_t)n * sizeof *rs->pov_obj_up);
    if (rs->pov_obj_box == NULL || rs->pov_obj_infinite == NULL || rs->pov_obj_up == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for the scene tree");
    }
    for (uint32_t i = 0; i < n; ++i) {
        pov_box b = object_box(rs, i);
        rs->pov_obj_box[i] = b;
        float vol = (b.len[0] * b.len[1]) * b.len[2];
        rs->pov_obj_infinite[i] = vol > 2e10f;
    }
    return core__pov_tree_build_scene(&rs->pov_scene_tree, rs->pov_obj_box, rs->pov_obj_infinite,
                                      n, rs->pov_obj_up, err);
}

/* POV-Ray's record of every scene triangle, mesh by mesh (shared by a mesh's
 * instances), and the box slack its hits need: a hit on POV-Ray's float plane (and, in a
 * transformed mesh, on the object-space triangle taken back to world space) can lie a
 * few float steps off the world corners the tree was built over. */
static bo_status prepare_povray(render_scene *rs, const mesh *world, bo_error *err) {
    const scene *s = rs->s;
    rs->pov_first = malloc(((size_t)s->n_meshes + 1) * sizeof *rs->pov_first);
    if (rs->pov_first == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for POV-Ray's triangles");
    }
    uint64_t n = 0;
    for (uint32_t i = 0; i < s->n_meshes; ++i) {
        rs->pov_first[i] = (uint32_t)n;
        n += s->meshes[i].n_triangles;
    }
    if (n > UINT32_MAX) {
        return bo_error_set(err, BO_ERR_LIMIT, "render: too many triangles");
    }
    rs->pov_first[s->n_meshes] = (uint32_t)n;
    rs->pov = malloc((n > 0 ? (size_t)n : 1) * sizeof *rs->pov);
    if (rs->pov == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for POV-Ray's triangles");
    }
    rs->pov_up = malloc((n > 0 ? (size_t)n : 1) * sizeof *rs->pov_up);
    if (rs->pov_up == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for POV-Ray's triangles");
    }
    for (uint32_t i = 0; i < s->n_meshes; ++i) {
        const scene_mesh *m = &s->meshes[i];
        pov_tri *recs = rs->pov + rs->pov_first[i];
        uint32_t *up = rs->pov_up + rs->pov_first[i];
        bo_status st = core__pov_tri_setup_mesh(m, recs, err);
        for (uint32_t t = 0; t < m->n_triangles; ++t) {
            up[t] = POV_TREE_NONE;
        }
        /* mesh and mesh2 are walked through their box tree; a plain triangle is its own
         * object. */
        if (st == BO_OK && m->positions_f64 == NULL) {
            st = core__pov_tree_add_mesh(&rs->pov_tree, recs, m->n_triangles, up, err);
        }
        if (st != BO_OK) {
            return st;
        }
    }
    bo_status st = prepare_povray_scene_tree(rs, err);
    if (st != BO_OK) {
        return st;
    }
    aabb b = mesh_bounds(world);
    rs->pov_bounds = b;
    float big = 0.0f;
    for (int k = 0; k < 3; ++k) {
        big = fmaxf(big, fmaxf(fabsf(b.min[k]), fabsf(b.max[k])));
    }
    rs->pov_slack = 8.0f * FLT_EPSILON * big + 1e-6f;
    return BO_OK;
}

/* Frobenius norm of the 3x3 part: at least the largest factor by which it stretches a
 * direction. */
static double frobenius3(const mat4 *a) {
    double sum = 0.0;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            sum += a->m[r][c] * a->m[r][c];
        }
    }
    return sqrt(sum);
}

/* A unit world ray has, in instance i's space, a direction of length len_i with
 * 1/|M_i| <= len_i <= |M_i^-1| (Frobenius norms bound the stretch): object depth
 * t * len_i is <= 1e-6 for every instance below 1e-6 / max |M_i^-1|, and >= 1e7 beyond
 * 1e7 * max |M_i|. Rounded outwards to float, with room for the float t. */
static void depth_window(render_scene *rs) {
    double max_inv = 1.0, max_fwd = 1.0; /* plain triangles: the identity */
    for (uint32_t i = 0; i < rs->s->n_instances; ++i) {
        double a = frobenius3(&rs->inv[i]), b = frobenius3(&rs->s->instances[i].transform);
        max_inv = a > max_inv ? a : max_inv;
        max_fwd = b > max_fwd ? b : max_fwd;
    }
    rs->depth_lo = (float)(0.5 * RENDER__DEPTH_TOLERANCE / max_inv);
    double hi = 2.0 * RENDER__MAX_DISTANCE * max_fwd;
    rs->depth_hi = hi < (double)FLT_MAX ? (float)hi : FLT_MAX;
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
    rs->inst_first = malloc(((size_t)s->n_instances + 1) * sizeof *rs->inst_first);
    rs->inv = malloc((s->n_instances > 0 ? s->n_instances : 1) * sizeof *rs->inv);
    rs->inv_identity = malloc((s->n_instances > 0 ? s->n_instances : 1) * sizeof *rs->inv_identity);
    bo_status st = BO_OK;
    if (rs->inst_first == NULL || rs->inv == NULL || rs->inv_identity == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for %u instances",
                          s->n_instances);
        goto fail;
    }
    uint32_t t = 0;
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        if (!mat4_invert(&s->instances[i].transform, &rs->inv[i])) {
            st = bo_error_set(err, BO_ERR_INVALID_ARG,
                              "render: the transform of instance %u cannot be inverted", i);
            goto fail;
        }
        rs->inv_identity[i] = mat4_is_identity(&rs->inv[i]);
        rs->inst_first[i] = t;
        t += instance_tris(s, i);
    }
    rs->inst_first[s->n_instances] = t;
    depth_window(rs);
    /* The corners stay the world floats POV-Ray stores, however far from the origin:
     * rays start in double precision (ray_precise), not in a frame moved near the scene. */
    ray_bvh_config rcfg;
    ray_bvh_config_defaults(&rcfg);
    rcfg.width = cfg->bvh_width;
    rcfg.n_threads = cfg->n_threads;
    st = ray_bvh_create(tree, world, &rcfg, &rs->camera_bvh, err);
    if (st == BO_OK) {
        st = map_slots(rs, err);
    }
    if (st != BO_OK) {
        goto fail;
    }
    for (uint32_t l = 0; l < s->n_lights; ++l) {
        if (!s->lights[l].shadowless) {
            rs->shadows = true;
        }
    }
    if (rs->shadows) {
        st = prepare_shadows(rs, err);
        if (st != BO_OK) {
            goto fail;
        }
    }
    if (cfg->intersect == RENDER_INTERSECT_POVRAY) {
        st = prepare_povray(rs, world, err);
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

const ray_bvh *render_scene_ray_bvh(const render_scene *rs) {
    return rs->camera_bvh;
}

void render_scene_destroy(render_scene *rs) {
    if (rs == NULL) {
        return;
    }
    ray_bvh_destroy(rs->camera_bvh);
    free(rs->objects);
    free(rs->obj_tris);
    free(rs->inv);
    free(rs->inv_identity);
    free(rs->pov);
    free(rs->pov_first);
    free(rs->pov_up);
    core__pov_tree_release(&rs->pov_tree);
    free(rs->pov_obj_box);
    free(rs->pov_obj_infinite);
    free(rs->pov_obj_up);
    core__pov_tree_release(&rs->pov_scene_tree);
    free(rs->inst_first);
    free(rs->tri_slot);
    free(rs);
}
