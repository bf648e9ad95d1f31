/* One 32x32 block of a render: camera rays, POV-Ray shading and shadow rays, and the
 * record of one pixel for render_inspect_pixel. */
#include "core/camera.h"
#include "core/raycast_packet.h"
#include "core/render.h"
#include "render_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define EPS        1e-10
#define MIN_DEPTH  1e-4
#define SHADOW_TOL 1e-3
#define NO_OBJECT  UINT32_MAX

static double dot3(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static void normalize3(double v[3]) {
    double len = sqrt(dot3(v, v));
    if (len > 0.0) {
        v[0] /= len;
        v[1] /= len;
        v[2] /= len;
    }
}

/* Instances ruled out for one ray: POV-Ray takes one hit per mesh, its nearest, and
 * applies the ray's window to that hit alone (docs/povray-rules.md), so a mesh whose
 * nearest hit falls before the window gives no hit at all for that ray. */
#define MASK_MAX 32u

typedef struct inst_mask {
    uint32_t n;
    uint32_t inst[MASK_MAX];
} inst_mask;

static bool is_masked(const inst_mask *m, uint32_t ii) {
    for (uint32_t k = 0; k < m->n; ++k) {
        if (m->inst[k] == ii) {
            return true;
        }
    }
    return false;
}

/* False when the mask is full (then the ray is given up as a miss: 32 meshes each with a
 * hit before the window, on one ray, is no scene anyone renders). */
static bool mask_add(inst_mask *m, uint32_t ii) {
    if (m->n == MASK_MAX) {
        return false;
    }
    m->inst[m->n++] = ii;
    return true;
}

/* The length, in instance ii's object space, of the world direction d: the factor from
 * world depth to the object depth POV-Ray's triangle window applies to. */
static double object_len(const render_scene *rs, uint32_t ii, const float d[3]) {
    double w[3] = {(double)d[0], (double)d[1], (double)d[2]}, o[3];
    if (rs->inv_identity[ii]) {
        return sqrt(dot3(w, w));
    }
    mat4_apply_dir(&rs->inv[ii], w, o);
    return sqrt(dot3(o, o));
}

/* POV-Ray's test (RENDER_INTERSECT_POVRAY) on one world triangle, for ray_bvh's
 * traversal: the world ray taken into the triangle's mesh space once per instance
 * (rays meet a mesh's triangles in runs), POV-Ray's record tested there, the depth back
 * in world units (t / len). */
typedef struct pov_ctx {
    const render_scene *rs;
    const double *org, *dir; /* the world ray: the point and unit direction, in double */
    uint32_t inst;           /* the instance of o_org, o_dir, len; UINT32_MAX: none yet */
    double o_org[3], o_dir[3], len;
    pov_rayinfo box_ray;     /* the object-space ray as the mesh's box walk sees it */
    /* The ray reaches objects through POV-Ray's scene-level tree (camera rays and the
     * main shadow test; the shadow cache tests its object directly). */
    bool scene_walk;
    bool world_ray_set, inst_reached;
    pov_rayinfo world_ray; /* the world ray as the scene tree's box tests see it */
} pov_ctx;

/* Whether POV-Ray's walk of its scene tree reaches instance ii along c's world ray:
 * the object's own box and its ancestors' pass the float box test (rule 3.6.4). */
static bool scene_reaches(pov_ctx *c, uint32_t ii) {
    const render_scene *rs = c->rs;
    if (!c->scene_walk || rs->pov_obj_up == NULL) {
        return true;
    }
    if (!c->world_ray_set) {
        core__pov_rayinfo(c->org, c->dir, &c->world_ray);
        c->world_ray_set = true;
    }
    if (!rs->pov_obj_infinite[ii] &&
        !core__pov_box_entered(&c->world_ray, rs->pov_obj_box[ii].ll, rs->pov_obj_box[ii].len)) {
        return false;
    }
    return core__pov_tree_reaches(&rs->pov_scene_tree, rs->pov_obj_up[ii], &c->world_ray);
}

/* The index of POV-Ray's record of world triangle t (instance ii) in rs->pov. */
static uint32_t pov_index(const render_scene *rs, uint32_t t, uint32_t ii) {
    const scene_instance *in = &rs->s->instances[ii];
    return rs->pov_first[in->mesh_idx] + (t - rs->inst_first[ii]);
}

static const pov_tri *pov_record(const render_scene *rs, uint32_t t, uint32_t ii) {
    return rs->pov + pov_index(rs, t, ii);
}

/* The world depth of the POV-Ray hit of world triangle t (instance ii), if any. */
static bool pov_depth(pov_ctx *c, uint32_t t, uint32_t ii, double *depth) {
    const render_scene *rs = c->rs;
    if (ii != c->inst) {
        const scene_mesh *m = &rs->s->meshes[rs->s->instances[ii].mesh_idx];
        /* A plain triangle is set up in world space (POV-Ray transforms its corners). */
        const mat4 *inv = m->positions_f64 != NULL || rs->inv_identity[ii] ? NULL : &rs->inv[ii];
        core__pov_ray_to_object(inv, c->org, c->dir, c->o_org, c->o_dir, &c->len);
        core__pov_rayinfo(c->o_org, c->o_dir, &c->box_ray);
        c->inst = ii;
        c->inst_reached = scene_reaches(c, ii);
    }
    if (!c->inst_reached) {
        return false;
    }
    uint32_t ri = pov_index(rs, t, ii);
    const pov_tri *rec = rs->pov + ri;
    /* A mesh face is tested only when the walk of the mesh's box tree reaches its leaf
     * box: every box on the way, its own and its ancestors' in POV-Ray's tree, tested
     * with the float origin of the box-test ray (rules 3.6.2, 3.6.3). Rays through
     * shared edges far from the origin, or where an ancestor's box rounds just short of
     * a face's, miss faces the triangle test alone would accept. */
    if (rs->pov_up[ri] != POV_TREE_NONE) {
        float ll[3], len[3];
        core__pov_tri_leaf_box(rec, ll, len);
        if (!core__pov_box_entered(&c->box_ray, ll, len) ||
            !core__pov_tree_reaches(&rs->pov_tree, rs->pov_up[ri], &c->box_ray)) {
            return false;
        }
    }
    double t_obj;
    if (!core__pov_tri_intersect(rec, c->o_org, c->o_dir, &t_obj)) {
        return false;
    }
    *depth = t_obj / c->len;
    return true;
}

static bool pov_test(void *ctx, uint32_t prim, float tmin, float tmax, float *t) {
    pov_ctx *c = ctx;
    double depth;
    if (!pov_depth(c, prim, render__instance_of(c->rs, prim), &depth)) {
        return false;
    }
    *t = (float)depth;
    return *t >= tmin && *t <= tmax;
}

/* The box slack of a POV-Ray query: the scene's (prepare_povray), plus how far the
 * double direction of the test strays from the float one of the boxes over the ray's
 * longest possible path (to the far end of the window). */
static float pov_query_slack(const render_scene *rs, const ray_precise *r, const double *dir) {
    double dev = 0.0;
    for (int k = 0; k < 3; ++k) {
        dev += fabs(dir[k] - (double)r->dir[k]);
    }
    double far2 = 0.0; /* squared distance to the bounds' farthest corner */
    for (int k = 0; k < 3; ++k) {
        double a = fabs((double)rs->pov_bounds.min[k] - r->org[k]);
        double b = fabs((double)rs->pov_bounds.max[k] - r->org[k]);
        far2 += (a > b ? a : b) * (a > b ? a : b);
    }
    double reach = sqrt(far2);
    if ((double)r->tmax < reach) {
        reach = (double)r->tmax;
    }
    return (float)((double)rs->pov_slack + 2.0 * dev * reach);
}

/* Which triangles of the camera tree a query sees: all, or those whose key (render.c,
 * prepare_shadows) is in [lo, hi]. */
typedef struct key_range {
    bool keyed;
    uint32_t lo, hi;
} key_range;

static const key_range ALL_TRIANGLES = {false, 0, 0};

/* The casters of object obj (which has some). */
static key_range object_keys(const render_scene *rs, uint32_t obj) {
    if (!rs->casters_keyed && rs->n_shadow_keys == 1) {
        return ALL_TRIANGLES; /* the one object casting, and every triangle casts */
    }
    uint32_t k = rs->objects[obj].key;
    return (key_range){true, k, k};
}

/* One closest-hit query of r over the camera tree, by the scene's triangle test. dir:
 * r's direction in double (the POV-Ray test uses it; the watertight one uses r->dir).
 * scene_walk: the POV-Ray test reaches objects through POV-Ray's scene tree (pov_ctx). */
static bool query_hit(const render_scene *rs, key_range keys, const ray_precise *r,
                      const double *dir, bool scene_walk, ray_hit *h, ray_counters *cnt) {
    ray_query q;
    ray_query_defaults(&q);
    q.keyed = keys.keyed;
    q.key_lo = keys.lo;
    q.key_hi = keys.hi;
    if (rs->pov == NULL) {
        return ray_bvh_intersect_query(rs->camera_bvh, r, &q, h, cnt);
    }
    pov_ctx c = {.rs = rs, .org = r->org, .dir = dir, .inst = UINT32_MAX,
                 .scene_walk = scene_walk};
    q.test = pov_test;
    q.test_ctx = &c;
    q.slack = pov_query_slack(rs, r, dir);
    return ray_bvh_intersect_query(rs->camera_bvh, r, &q, h, cnt);
}

/* Along r, the nearest triangle hit among `keys` that counts for its mesh, among
 * instances not in mask: its object depth in (DEPTH_TOLERANCE, MAX_DISTANCE). Returns
 * the world triangle, or RAY_NO_HIT; *h is the hit and *inst its instance. r->tmin moves
 * past hits that do not count; a mesh hit beyond MAX_DISTANCE joins the mask (its
 * farther hits are beyond too). first (NULL: none) is the first query's answer, already
 * traced (in a packet). */
static uint32_t next_hit(const render_scene *rs, key_range keys, ray_precise *r,
                         const double *dir, bool scene_walk, inst_mask *mask,
                         const ray_hit *first, ray_hit *h, uint32_t *inst, ray_counters *cnt) {
    for (;;) {
        if (first != NULL) {
            *h = *first;
            first = NULL;
            if (h->prim_idx == RAY_NO_HIT) {
                return RAY_NO_HIT;
            }
        } else if (!query_hit(rs, keys, r, dir, scene_walk, h, cnt)) {
            return RAY_NO_HIT;
        }
        uint32_t t = h->prim_idx;
        uint32_t ii = render__instance_of(rs, t);
        if (is_masked(mask, ii)) {
            r->tmin = nextafterf(h->t, INFINITY);
            continue;
        }
        /* POV-Ray's own test applies its object-space window itself. */
        double depth = rs->pov == NULL ? (double)h->t * object_len(rs, ii, r->dir) : 0.0;
        if (rs->pov == NULL && depth <= RENDER__DEPTH_TOLERANCE) {
            r->tmin = nextafterf(h->t, INFINITY);
            continue;
        }
        if (rs->pov == NULL && depth >= RENDER__MAX_DISTANCE) {
            if (!mask_add(mask, ii)) {
                return RAY_NO_HIT;
            }
            continue;
        }
        *inst = ii;
        return t;
    }
}

/* A shadow ray's blocker: the mesh instance, the world triangle of its nearest hit and
 * that hit's world depth. */
typedef struct blocker {
    uint32_t inst, tri;
    double depth;
} blocker;

/* POV-Ray's walk of one mesh (rule 2.1.3), for a shadow ray whose nearest hit on that
 * mesh falls before the window: the walk pops leaves in order of their box's entry key
 * and stops at the first key beyond the last hit it pushed, so it can push farther hits
 * besides the nearest, and the window then takes the nearest pushed hit inside it. Only
 * the leaves with a hit matter (the others change nothing), so the walk is replayed over
 * the mesh's hits along the whole ray. */
typedef struct walk_hit {
    double key, w; /* the leaf box's entry key (object space) and the hit's world depth */
    uint32_t tri;
} walk_hit;

#define WALK_MAX 64u /* more hits of one mesh on one ray: the nearest-hit rule stands */

typedef struct walk_ctx {
    pov_ctx pov; /* the instance is reached already: no scene walk */
    uint32_t inst;
    uint32_t n;
    bool full;
    walk_hit hits[WALK_MAX];
} walk_ctx;

static void walk_add(walk_ctx *c, uint32_t wt) {
    const render_scene *rs = c->pov.rs;
    uint32_t ii = render__instance_of(rs, wt);
    double w;
    if (ii != c->inst || !pov_depth(&c->pov, wt, ii, &w)) {
        return;
    }
    if (c->n == WALK_MAX) {
        c->full = true;
        return;
    }
    float ll[3], len[3];
    double key = 0.0;
    core__pov_tri_leaf_box(rs->pov + pov_index(rs, wt, ii), ll, len);
    (void)core__pov_box_entry(&c->pov.box_ray, ll, len, &key); /* pov_depth passed it */
    c->hits[c->n++] = (walk_hit){.key = key, .w = w, .tri = wt};
}

static bool walk_collect(void *ctx, uint32_t prim, float tmin, float tmax, float *t) {
    walk_ctx *c = ctx;
    walk_add(c, prim);
    (void)tmin;
    (void)tmax;
    (void)t;
    return false; /* never a hit: the traversal visits every box along the ray */
}

/* The walk over the collected hits: the nearest pushed one at world depth in (from, hi). */
static bool walk_pushed(walk_ctx *c, double from, double hi, blocker *b) {
    if (c->full) {
        return false;
    }
    for (uint32_t i = 1; i < c->n; ++i) { /* by key; equal keys keep their order */
        walk_hit x = c->hits[i];
        uint32_t j = i;
        while (j > 0 && c->hits[j - 1].key > x.key) {
            c->hits[j] = c->hits[j - 1];
            --j;
        }
        c->hits[j] = x;
    }
    double best = POV_TRI_BOUND_HUGE; /* object space, as the keys */
    bool found = false;
    for (uint32_t i = 0; i < c->n && c->hits[i].key <= best; ++i) {
        const walk_hit *x = &c->hits[i];
        best = x->w * c->pov.len;
        if (x->w > from && x->w < hi && (!found || x->w < b->depth)) {
            *b = (blocker){.inst = c->inst, .tri = x->tri, .depth = x->w};
            found = true;
        }
    }
    return found;
}

/* walk_pushed for the casting instance ii along r, over its object's triangles. */
static bool walk_bvh(const render_scene *rs, const ray_precise *r0, const double *dir,
                     uint32_t ii, double from, double hi, blocker *b) {
    walk_ctx c = {.pov = {.rs = rs, .org = r0->org, .dir = dir, .inst = UINT32_MAX},
                  .inst = ii};
    ray_precise r = *r0;
    r.tmin = rs->depth_lo; /* the whole ray: hits beyond the window change the walk too */
    r.tmax = rs->depth_hi;
    key_range keys = object_keys(rs, rs->s->instances[ii].object_idx);
    ray_query q;
    ray_query_defaults(&q);
    q.test = walk_collect;
    q.test_ctx = &c;
    q.slack = pov_query_slack(rs, &r, dir);
    q.keyed = keys.keyed;
    q.key_lo = keys.lo;
    q.key_hi = keys.hi;
    ray_hit h;
    ray_counters cnt = {0};
    (void)ray_bvh_intersect_query(rs->camera_bvh, &r, &q, &h, &cnt);
    return walk_pushed(&c, from, hi, b);
}

/* Whether, along r (window [r->tmin, r->tmax]), some mesh among `keys` whose nearest
 * hit counts has that hit at depth >= from; *b is the nearest such mesh. With POV-Ray's
 * test, a mesh whose nearest hit falls before from still counts with a farther hit its
 * walk pushes (walk_bvh). */
static bool first_mesh_from(const render_scene *rs, key_range keys, ray_precise r,
                            const double *dir, bool scene_walk, double from, blocker *b,
                            ray_counters *cnt) {
    inst_mask mask = {0};
    const ray_precise r0 = r;
    blocker alt;
    bool have_alt = false; /* the nearest pushed hit of a mesh masked so far */
    for (;;) {
        ray_hit h;
        uint32_t ii = 0;
        uint32_t t = next_hit(rs, keys, &r, dir, scene_walk, &mask, NULL, &h, &ii, cnt);
        if (t == RAY_NO_HIT) {
            if (have_alt) {
                *b = alt;
            }
            return have_alt;
        }
        if ((double)h.t > from) {
            *b = (blocker){.inst = ii, .tri = t, .depth = (double)h.t};
            if (have_alt && alt.depth < b->depth) {
                *b = alt;
            }
            return true;
        }
        blocker p;
        if (rs->pov != NULL && walk_bvh(rs, &r0, dir, ii, from, (double)r0.tmax, &p) &&
            (!have_alt || p.depth < alt.depth)) {
            alt = p;
            have_alt = true;
        }
        if (!mask_add(&mask, ii)) {
            return have_alt;
        }
    }
}

/* The same for an object small enough to be tested by a loop over its triangles. */
static bool first_mesh_from_loop(const render_scene *rs, const render__object *o,
                                 const ray_precise *r, const double *dir, double from,
                                 blocker *b, render_stats *st) {
    /* Each instance's nearest counting hit, then the window on those. */
    uint32_t inst[RENDER__OBJECT_LOOP_MAX], tri[RENDER__OBJECT_LOOP_MAX];
    double near[RENDER__OBJECT_LOOP_MAX];
    uint32_t n = 0;
    /* One object-space ray per instance, kept across the loop (pov_depth). */
    pov_ctx pc = {.rs = rs, .org = r->org, .dir = dir, .inst = UINT32_MAX};
    for (uint32_t i = 0; i < o->count; ++i) {
        uint32_t t = rs->obj_tris[o->first + i];
        const float *c = render__corners(rs, t);
        ray_hit h;
        st->shadow.tri_tests++;
        uint32_t ii = render__instance_of(rs, t);
        if (rs->pov != NULL) {
            if (!pov_test(&pc, t, r->tmin, r->tmax, &h.t)) {
                continue;
            }
        } else {
            if (c == NULL || !ray_triangle_intersect_precise(r, c, c + 3, c + 6, &h)) {
                continue; /* degenerate ones are never hit */
            }
            double depth = (double)h.t * object_len(rs, ii, r->dir);
            if (depth <= RENDER__DEPTH_TOLERANCE || depth >= RENDER__MAX_DISTANCE) {
                continue;
            }
        }
        uint32_t k = 0;
        while (k < n && inst[k] != ii) {
            ++k;
        }
        if (k == n) {
            inst[n] = ii;
            tri[n] = t;
            near[n++] = (double)h.t;
        } else if ((double)h.t < near[k]) {
            tri[k] = t;
            near[k] = (double)h.t;
        }
    }
    for (uint32_t k = 0; k < n; ++k) {
        if (near[k] > from) {
            *b = (blocker){.inst = inst[k], .tri = tri[k], .depth = near[k]};
            return true;
        }
        if (rs->pov != NULL) { /* as first_mesh_from: the walk's farther pushed hits */
            walk_ctx wc = {.pov = {.rs = rs, .org = r->org, .dir = dir, .inst = UINT32_MAX},
                           .inst = inst[k]};
            for (uint32_t i = 0; i < o->count; ++i) {
                walk_add(&wc, rs->obj_tris[o->first + i]);
            }
            if (walk_pushed(&wc, from, (double)r->tmax, b)) {
                return true;
            }
        }
    }
    return false;
}

/* The cached object blocks: one of its meshes has its nearest hit at depth in
 * (MIN_ISECT_DEPTH, dist). */
static bool object_blocks(const render_scene *rs, uint32_t obj, ray_precise r, const double *dir,
                          blocker *b, render_stats *st) {
    const render__object *o = &rs->objects[obj];
    if (o->looped) {
        return first_mesh_from_loop(rs, o, &r, dir, MIN_DEPTH, b, st);
    }
    return first_mesh_from(rs, object_keys(rs, obj), r, dir, false, MIN_DEPTH, b, &st->shadow);
}

/* The inspector's record of a blocked light. */
static void note_blocker(render_light_probe *lp, const render_scene *rs, const blocker *b,
                         bool by_cache) {
    if (lp == NULL) {
        return;
    }
    lp->blocked = true;
    lp->by_cache = by_cache;
    lp->blocker_instance = b->inst;
    lp->blocker_object = rs->s->instances[b->inst].object_idx;
    lp->blocker_triangle = b->tri;
    lp->blocker_depth = b->depth;
}

/* Section 7: whether light l is blocked between p and the light at distance dist. The
 * shadow ray starts at p itself, in double (povray-rules.md). lp (NULL allowed) gets the
 * blocker. */
static bool shadowed(const render_scene *rs, render__tracer *wk, uint32_t l, const double p[3],
                     const double dir[3], double dist, render_light_probe *lp) {
    if (rs->n_shadow_keys == 0) {
        return false; /* nothing casts */
    }
    ray_precise r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = p[k];
        r.dir[k] = (float)dir[k];
    }
    r.tmin = rs->depth_lo;
    uint32_t cached = wk->cache[l];
    if (cached != NO_OBJECT) {
        r.tmax = nextafterf((float)dist, 0.0f);
        wk->st.cache_tests++;
        blocker b;
        if (object_blocks(rs, cached, r, dir, &b, &wk->st)) {
            note_blocker(lp, rs, &b, true);
            wk->st.cache_hits++;
            wk->st.shadow_blocked++;
            return true;
        }
    }
    r.tmax = nextafterf((float)(dist - SHADOW_TOL), 0.0f);
    wk->st.shadow_rays++;
    if (!(r.tmax >= r.tmin)) {
        return false;
    }
    blocker b;
    key_range casters = {rs->casters_keyed, 0, rs->n_shadow_keys - 1};
    if (!first_mesh_from(rs, casters, r, dir, true, SHADOW_TOL, &b, &wk->st.shadow)) {
        return false;
    }
    note_blocker(lp, rs, &b, false);
    wk->cache[l] = rs->s->instances[b.inst].object_idx;
    wk->st.shadow_blocked++;
    return true;
}

/* The world-space shading normal of world triangle t at barycentric (u, v), unit. */
static void shading_normal(const render_scene *rs, uint32_t t, double u, double v, double n[3]) {
    const scene *s = rs->s;
    uint32_t ii = render__instance_of(rs, t), lt = t - rs->inst_first[ii];
    const scene_instance *in = &s->instances[ii];
    const scene_mesh *m = &s->meshes[in->mesh_idx];
    bool flat = (m->tri_flags[lt] & SCENE_TRI_FLAT) != 0 || m->n_normals == 0;
    double on[3];
    if (m->positions_f64 != NULL) { /* plain triangle: world space, double */
        const double *q = m->positions_f64;
        if (flat || m->normals_f64 == NULL) {
            double e1[3], e2[3];
            for (int k = 0; k < 3; ++k) {
                e1[k] = q[6 + k] - q[k];
                e2[k] = q[3 + k] - q[k];
            }
            cross3(e1, e2, n);
        } else {
            const double *nn = m->normals_f64;
            for (int k = 0; k < 3; ++k) {
                n[k] = (1.0 - u - v) * nn[k] + u * nn[3 + k] + v * nn[6 + k];
            }
        }
        normalize3(n);
        return;
    }
    const uint32_t *ix = m->indices + 3 * (size_t)lt;
    if (flat) {
        const float *p1 = m->positions + 3 * (size_t)ix[0];
        const float *p2 = m->positions + 3 * (size_t)ix[1];
        const float *p3 = m->positions + 3 * (size_t)ix[2];
        double e1[3], e2[3];
        for (int k = 0; k < 3; ++k) {
            e1[k] = (double)p3[k] - (double)p1[k];
            e2[k] = (double)p2[k] - (double)p1[k];
        }
        cross3(e1, e2, on);
        normalize3(on);
        for (int k = 0; k < 3; ++k) {
            on[k] = (double)(float)on[k]; /* POV-Ray stores the plane normal as float */
        }
    } else {
        const uint32_t *nx = m->normal_indices + 3 * (size_t)lt;
        const float *n1 = m->normals + 3 * (size_t)nx[0];
        const float *n2 = m->normals + 3 * (size_t)nx[1];
        const float *n3 = m->normals + 3 * (size_t)nx[2];
        for (int k = 0; k < 3; ++k) {
            on[k] = (1.0 - u - v) * (double)n1[k] + u * (double)n2[k] + v * (double)n3[k];
        }
    }
    mat4_apply_normal(&rs->inv[ii], on, n);
    normalize3(n);
}

/* RENDER_INTERSECT_POVRAY: POV-Ray's hit point (rule 4.1: o + depth * d in world space,
 * in double) and its unit world normal: the stored plane normal of a flat face, or
 * POV-Ray's interpolation at the object-space point for a smooth one. */
static void pov_point_normal(const render_scene *rs, uint32_t t, uint32_t ii, const double o[3],
                             const double d[3], double p[3], double n[3]) {
    pov_ctx c = {.rs = rs, .org = o, .dir = d, .inst = UINT32_MAX};
    double depth = 0.0;
    (void)pov_depth(&c, t, ii, &depth); /* the traversal found this hit */
    for (int k = 0; k < 3; ++k) {
        p[k] = o[k] + depth * d[k];
    }
    const pov_tri *rec = pov_record(rs, t, ii);
    const scene_mesh *m = &rs->s->meshes[rs->s->instances[ii].mesh_idx];
    uint32_t lt = t - rs->inst_first[ii];
    bool plain = m->positions_f64 != NULL;
    bool to_world = !plain && !rs->inv_identity[ii];
    double on[3];
    if ((m->tri_flags[lt] & SCENE_TRI_FLAT) != 0 || m->n_normals == 0) {
        for (int k = 0; k < 3; ++k) {
            on[k] = rec->precision == POV_TRI_F64 ? rec->f64.n[k] : (double)rec->f32.n[k];
        }
    } else {
        double nn[3][3], ip[3];
        for (int v = 0; v < 3; ++v) {
            uint32_t cn = rec->corner[v];
            for (int k = 0; k < 3; ++k) {
                nn[v][k] = plain ? m->normals_f64[3 * cn + (uint32_t)k]
                                 : (double)m->normals[3 * (size_t)m->normal_indices[3 * (size_t)lt + cn] +
                                                      (size_t)k];
            }
        }
        if (to_world) {
            mat4_apply_point(&rs->inv[ii], p, ip);
        } else {
            memcpy(ip, p, sizeof ip);
        }
        core__pov_tri_smooth_normal(rec, nn[0], nn[1], nn[2], ip, on);
    }
    if (to_world) {
        mat4_apply_normal(&rs->inv[ii], on, n);
    } else {
        memcpy(n, on, sizeof on);
    }
    normalize3(n);
}

/* RENDER_INTERSECT_WATERTIGHT: the hit point, in double, on the plane of the world
 * triangle (hit, so not degenerate: it has its corners), and the shading normal. */
static void watertight_point_normal(const render_scene *rs, uint32_t t, const ray_hit *h,
                                    const double o[3], const double d[3], double p[3],
                                    double n[3]) {
    const float *c = render__corners(rs, t);
    double e1[3], e2[3], gn[3], rel[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)c[3 + k] - (double)c[k];
        e2[k] = (double)c[6 + k] - (double)c[k];
        rel[k] = (double)c[k] - o[k];
    }
    cross3(e1, e2, gn);
    double nd = dot3(gn, d);
    double depth = (double)h->t;
    if (fabs(nd) > 0.0) {
        double td = dot3(gn, rel) / nd;
        if (isfinite(td) && td > 0.0) {
            depth = td;
        }
    }
    for (int k = 0; k < 3; ++k) {
        p[k] = o[k] + depth * d[k];
    }
    shading_normal(rs, t, (double)h->u, (double)h->v, n);
}

static const scene_material *material_of(const render_scene *rs, uint32_t t) {
    const scene *s = rs->s;
    uint32_t ii = render__instance_of(rs, t), lt = t - rs->inst_first[ii];
    const scene_instance *in = &s->instances[ii];
    const scene_mesh *m = &s->meshes[in->mesh_idx];
    uint32_t mi = in->material_idx;
    if (m->materials != NULL && m->materials[lt] != SCENE_MATERIAL_INHERIT) {
        mi = m->materials[lt];
    }
    return &s->materials[mi];
}

/* Counting the triangles hit near one depth, for the inspector's ties: the traversal
 * calls this for every triangle in the boxes the window [lo, hi] meets, and it never
 * reports a hit, so the traversal visits them all. */
typedef struct same_depth {
    const render_scene *rs;
    const ray_precise *r;
    pov_ctx pov;
    uint32_t n;
} same_depth;

static bool count_near(void *ctx, uint32_t prim, float tmin, float tmax, float *t) {
    same_depth *c = ctx;
    const render_scene *rs = c->rs;
    uint32_t ii = render__instance_of(rs, prim);
    float ht;
    if (rs->pov != NULL) {
        if (!pov_test(&c->pov, prim, tmin, tmax, &ht)) {
            return false;
        }
    } else {
        const float *v = render__corners(rs, prim);
        ray_hit h;
        if (v == NULL || !ray_triangle_intersect_precise(c->r, v, v + 3, v + 6, &h)) {
            return false;
        }
        double depth = (double)h.t * object_len(rs, ii, c->r->dir);
        if (depth <= RENDER__DEPTH_TOLERANCE || depth >= RENDER__MAX_DISTANCE) {
            return false;
        }
        ht = h.t;
    }
    if (ht >= tmin && ht <= tmax) {
        c->n++;
    }
    (void)t;
    return false;
}

/* Triangles the camera ray (o, unit d) meets within 1e-5 x depth of depth. */
static uint32_t count_same_depth(const render_scene *rs, const double o[3], const double d[3],
                                 double depth) {
    ray_precise r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = o[k];
        r.dir[k] = (float)d[k];
    }
    r.tmin = nextafterf((float)(depth * (1.0 - 1e-5)), 0.0f);
    r.tmax = nextafterf((float)(depth * (1.0 + 1e-5)), INFINITY);
    same_depth c = {.rs = rs, .r = &r, .pov = {.rs = rs, .org = r.org, .dir = d, .scene_walk = true,
                                                 .inst = UINT32_MAX}};
    ray_hit h;
    ray_counters cnt = {0};
    float slack = rs->pov != NULL ? pov_query_slack(rs, &r, d) : 0.0f;
    (void)ray_bvh_intersect_with(rs->camera_bvh, &r, count_near, &c, slack, &h, &cnt);
    return c.n;
}

/* The inspector's record of the hit. */
static void note_hit(render_pixel_probe *pr, const render_scene *rs, uint32_t t, uint32_t ii,
                     const double o[3], const double d[3], const double p[3],
                     const double n[3]) {
    const scene_instance *in = &rs->s->instances[ii];
    const scene_mesh *m = &rs->s->meshes[in->mesh_idx];
    pr->hit = true;
    pr->triangle = t;
    pr->instance = ii;
    pr->object = in->object_idx;
    pr->mesh = in->mesh_idx;
    pr->mesh_triangle = t - rs->inst_first[ii];
    pr->smooth = (m->tri_flags[pr->mesh_triangle] & SCENE_TRI_FLAT) == 0 && m->n_normals > 0;
    double rel[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
    pr->depth = dot3(rel, d);
    memcpy(pr->point, p, sizeof pr->point);
    memcpy(pr->normal, n, sizeof pr->normal);
    pr->n_same_depth = count_same_depth(rs, o, d, pr->depth);
}

/* The camera ray's first query: from o along d over the whole depth window. */
static ray_precise camera_ray(const render_scene *rs, const double o[3], const double d[3]) {
    ray_precise r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = o[k];
        r.dir[k] = (float)d[k];
    }
    r.tmin = rs->depth_lo;
    r.tmax = rs->depth_hi;
    return r;
}

/* The camera ray's hit (section 2.2): the nearest mesh whose own nearest hit is at
 * MIN_ISECT_DEPTH or farther. Returns its world triangle (*h, *ii its hit and instance)
 * or RAY_NO_HIT. first (NULL: none): the answer to camera_ray's query, traced already. */
static uint32_t camera_hit(const render_scene *rs, const double o[3], const double d[3],
                           const ray_hit *first, ray_hit *h, uint32_t *ii, ray_counters *cnt) {
    ray_precise r = camera_ray(rs, o, d);
    inst_mask mask = {0};
    uint32_t t = RAY_NO_HIT;
    while ((t = next_hit(rs, ALL_TRIANGLES, &r, d, true, &mask, first, h, ii, cnt)) !=
               RAY_NO_HIT &&
           (double)h->t < MIN_DEPTH) {
        first = NULL;
        if (!mask_add(&mask, *ii)) {
            return RAY_NO_HIT;
        }
    }
    return t;
}

/* Section 6 for the camera ray from o along unit d (first as in camera_hit). pr (NULL
 * allowed) records what the ray met; its lights array has one entry per scene light. */
static void trace_pixel(const render_scene *rs, render__tracer *wk, const double o[3],
                        const double d[3], const ray_hit *first, float out[3],
                        render_pixel_probe *pr) {
    const scene *s = rs->s;
    wk->st.primary_rays++;
    if (pr != NULL) {
        memcpy(pr->origin, o, sizeof pr->origin);
        memcpy(pr->dir, d, sizeof pr->dir);
    }
    ray_hit h;
    uint32_t ii = 0;
    uint32_t t = camera_hit(rs, o, d, first, &h, &ii, &wk->st.primary);
    if (t == RAY_NO_HIT) {
        for (int k = 0; k < 3; ++k) {
            out[k] = s->has_background ? (float)s->background[k] : 0.0f;
        }
        return;
    }
    wk->st.primary_hits++;
    double p[3], n[3];
    if (rs->pov != NULL) {
        pov_point_normal(rs, t, ii, o, d, p, n);
    } else {
        watertight_point_normal(rs, t, &h, o, d, p, n);
    }
    if (dot3(n, d) > 0.0) {
        for (int k = 0; k < 3; ++k) {
            n[k] = -n[k];
        }
    }
    if (pr != NULL) {
        note_hit(pr, rs, t, ii, o, d, p, n);
    }
    const scene_material *f = material_of(rs, t);
    double col[3];
    for (int k = 0; k < 3; ++k) {
        col[k] = f->pigment[k] * f->ambient[k] * s->ambient_light[k];
    }
    if (pr != NULL) {
        memcpy(pr->ambient, col, sizeof col);
    }
    for (uint32_t l = 0; l < s->n_lights; ++l) {
        const scene_light *li = &s->lights[l];
        double lv[3];
        for (int k = 0; k < 3; ++k) {
            lv[k] = li->position[k] - p[k];
        }
        double dist = sqrt(dot3(lv, lv));
        if (rs->pov != NULL) { /* POV-Ray's VInverseScaleEq: times 1/dist */
            double inv = 1.0 / dist;
            for (int k = 0; k < 3; ++k) {
                lv[k] *= inv;
            }
        } else {
            for (int k = 0; k < 3; ++k) {
                lv[k] /= dist;
            }
        }
        double att = 1.0;
        if (li->fade_power > 0.0 && fabs(li->fade_distance) > EPS) {
            att = 2.0 / (1.0 + pow(dist / li->fade_distance, li->fade_power));
        }
        double lc[3] = {li->colour[0] * att, li->colour[1] * att, li->colour[2] * att};
        double cosl = dot3(n, lv);
        render_light_probe *lp = pr != NULL ? &pr->lights[l] : NULL;
        if (lp != NULL) {
            lp->dist = dist;
            lp->cos_angle = cosl;
            lp->lit_side = cosl >= EPS;
            lp->shadowless = li->shadowless;
        }
        if (cosl < EPS) {
            continue;
        }
        if (!li->shadowless && shadowed(rs, wk, l, p, lv, dist, lp)) {
            continue;
        }
        double dif = f->diffuse * (f->brilliance == 1.0 ? cosl : pow(cosl, f->brilliance));
        for (int k = 0; k < 3; ++k) {
            col[k] += dif * f->pigment[k] * lc[k];
            if (lp != NULL) {
                lp->diffuse[k] = dif * f->pigment[k] * lc[k];
            }
        }
        if (li->shadowless) {
            continue;
        }
        if (f->phong > 0.0) {
            double dn = dot3(d, n), rv[3];
            for (int k = 0; k < 3; ++k) {
                rv[k] = d[k] - 2.0 * dn * n[k];
            }
            double kk = dot3(rv, lv);
            if (kk > 0.0 && (f->phong_size < 60.0 || kk > 0.0008)) {
                double ph = f->phong * pow(kk, f->phong_size);
                for (int k = 0; k < 3; ++k) {
                    col[k] += ph * lc[k];
                    if (lp != NULL) {
                        lp->phong[k] = ph * lc[k];
                    }
                }
            }
        }
        if (f->specular > 0.0) {
            double hv[3];
            for (int k = 0; k < 3; ++k) {
                hv[k] = (lv[k] - d[k]) / 2.0;
            }
            double hl = sqrt(dot3(hv, hv));
            if (hl > 0.0) {
                double kk = dot3(hv, n) / hl;
                if (kk > 0.0) {
                    double sp = f->specular * pow(kk, f->roughness_inv);
                    for (int k = 0; k < 3; ++k) {
                        col[k] += sp * lc[k];
                        if (lp != NULL) {
                            lp->specular[k] = sp * lc[k];
                        }
                    }
                }
            }
        }
    }
    for (int k = 0; k < 3; ++k) {
        out[k] = (float)col[k];
    }
}

/* The unit direction of the camera ray through pixel (i, j). */
static void camera_dir(const render__tracer *tr, uint32_t i, uint32_t j, double d[3]) {
    const scene_camera_view *cv = &tr->view;
    /* POV-Ray's own operand order in POV-Ray mode (povray-rules.md section 8.7). */
    double sy = tr->rs->pov != NULL
                    ? (((double)tr->h - 1.0) - ((double)j - 0.5)) / (double)tr->h - 0.5
                    : 0.5 - ((double)j + 0.5) / (double)tr->h;
    double sx = ((double)i + 0.5) / (double)tr->w - 0.5;
    for (int k = 0; k < 3; ++k) {
        d[k] = cv->direction[k] + sx * cv->right[k] + sy * cv->up[k];
    }
    if (tr->rs->pov != NULL) {
        double inv = 1.0 / sqrt(dot3(d, d));
        for (int k = 0; k < 3; ++k) {
            d[k] *= inv;
        }
    } else {
        normalize3(d);
    }
}

uint32_t render__camera_ties(const render__tracer *tr, uint32_t x, uint32_t y) {
    double d[3];
    camera_dir(tr, x, y, d);
    ray_hit h;
    uint32_t ii = 0;
    ray_counters cnt = {0};
    if (camera_hit(tr->rs, tr->view.location, d, NULL, &h, &ii, &cnt) == RAY_NO_HIT) {
        return 0;
    }
    return count_same_depth(tr->rs, tr->view.location, d, (double)h.t);
}

void render__trace_block(render__tracer *tr, uint32_t b, uint32_t last) {
    const render_scene *rs = tr->rs;
    const scene_camera_view *cv = &tr->view;
    uint32_t bx = b % tr->blocks_x, by = b / tr->blocks_x;
    uint32_t x0 = bx * RENDER__BLOCK, y0 = by * RENDER__BLOCK;
    uint32_t x1 = x0 + RENDER__BLOCK < tr->w ? x0 + RENDER__BLOCK : tr->w;
    uint32_t y1 = y0 + RENDER__BLOCK < tr->h ? y0 + RENDER__BLOCK : tr->h;
    for (uint32_t l = 0; l < rs->s->n_lights && !tr->keep_cache; ++l) {
        tr->cache[l] = NO_OBJECT; /* per block: the image must not depend on the threads */
    }
    for (uint32_t j = y0; j < y1; ++j) {
        for (uint32_t i0 = x0; i0 < x1; i0 += RAY_PACKET_SIZE) {
            /* The camera rays of up to 8 neighbouring pixels are one packet (the
             * watertight test; POV-Ray's test keeps its per-ray state, one by one). */
            uint32_t n = x1 - i0 < RAY_PACKET_SIZE ? x1 - i0 : RAY_PACKET_SIZE;
            double d[RAY_PACKET_SIZE][3];
            ray_precise rays[RAY_PACKET_SIZE];
            ray_hit first[RAY_PACKET_SIZE];
            for (uint32_t k = 0; k < n; ++k) {
                camera_dir(tr, i0 + k, j, d[k]);
                rays[k] = camera_ray(rs, cv->location, d[k]);
            }
            if (rs->pov == NULL) {
                ray_bvh_intersect_packet(rs->camera_bvh, rays, n, NULL, first, &tr->st.primary);
            }
            for (uint32_t k = 0; k < n; ++k) {
                uint32_t px = j * tr->w + i0 + k;
                trace_pixel(rs, tr, cv->location, d[k], rs->pov == NULL ? &first[k] : NULL,
                            tr->rgb + 3 * (size_t)px, px == last ? tr->probe : NULL);
                if (px == last) {
                    return;
                }
            }
        }
    }
}
