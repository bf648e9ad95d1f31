/* render_image: camera rays, POV-Ray shading and shadow rays, in 32x32 blocks on threads. */
#include "core/camera.h"
#include "core/render.h"
#include "render_internal.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BLOCK       32u
#define EPS         1e-10
#define MIN_DEPTH   1e-4
#define SHADOW_TOL  1e-3
#define NO_OBJECT   UINT32_MAX
#define MAX_THREADS 1024u

typedef struct job {
    const render_scene *rs;
    scene_camera_view view;
    uint32_t w, h, blocks_x, n_blocks;
    float *rgb;
    atomic_uint next;
    atomic_bool stop; /* the caller's cancel said so: every thread ends after its block */
    bool (*cancel)(void *user);
    void *cancel_user;
    /* The start gate: the clock starts once every thread is running, so that thread
     * start-up is not counted as rendering. */
    pthread_mutex_t gate_mu;
    pthread_cond_t gate_cv;
    uint32_t n_waiting; /* helper threads at the gate */
    bool open;
} job;

typedef struct worker {
    job *jb;
    uint32_t *cache; /* per light: last blocking object, NO_OBJECT when empty */
    render_stats st;
    pthread_t thread;
    bool started;
    bool polls_cancel; /* the calling thread: the only one that asks cancel */
    double t_end;      /* when it found no block left */
} worker;

static double now_seconds(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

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
    const uint32_t *map; /* the BVH's prim -> world triangle; NULL: identity */
    const double *org, *dir; /* the world ray: the point and unit direction, in double */
    uint32_t inst;           /* the instance of o_org, o_dir, len; UINT32_MAX: none yet */
    double o_org[3], o_dir[3], len;
} pov_ctx;

static const pov_tri *pov_record(const render_scene *rs, uint32_t t, uint32_t ii) {
    const scene_instance *in = &rs->s->instances[ii];
    return rs->pov + rs->pov_first[in->mesh_idx] + (t - rs->inst_first[ii]);
}

/* The world depth of the POV-Ray hit of world triangle t (instance ii), if any. */
static bool pov_depth(pov_ctx *c, uint32_t t, uint32_t ii, double *depth) {
    const render_scene *rs = c->rs;
    if (ii != c->inst) {
        const scene_mesh *m = &rs->s->meshes[rs->s->instances[ii].mesh_idx];
        /* A plain triangle is set up in world space (POV-Ray transforms its corners). */
        const mat4 *inv = m->positions_f64 != NULL || rs->inv_identity[ii] ? NULL : &rs->inv[ii];
        core__pov_ray_to_object(inv, c->org, c->dir, c->o_org, c->o_dir, &c->len);
        c->inst = ii;
    }
    double t_obj;
    if (!core__pov_tri_intersect(pov_record(rs, t, ii), c->o_org, c->o_dir, &t_obj)) {
        return false;
    }
    *depth = t_obj / c->len;
    return true;
}

static bool pov_test(void *ctx, uint32_t prim, float tmin, float tmax, float *t) {
    pov_ctx *c = ctx;
    uint32_t wt = c->map != NULL ? c->map[prim] : prim;
    double depth;
    if (!pov_depth(c, wt, render__instance_of(c->rs, wt), &depth)) {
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

/* One closest-hit query of r over bvh, by the scene's triangle test. dir: r's direction
 * in double (the POV-Ray test uses it; the watertight one uses r->dir). */
static bool query_hit(const render_scene *rs, const ray_bvh *bvh, const uint32_t *map,
                      const ray_precise *r, const double *dir, ray_hit *h, ray_counters *cnt) {
    if (rs->pov == NULL) {
        return ray_bvh_intersect_precise(bvh, r, h, cnt);
    }
    pov_ctx c = {.rs = rs, .map = map, .org = r->org, .dir = dir, .inst = UINT32_MAX};
    return ray_bvh_intersect_with(bvh, r, pov_test, &c, pov_query_slack(rs, r, dir), h, cnt);
}

/* Along r, the nearest triangle hit that counts for its mesh, among instances not in
 * mask: its object depth in (DEPTH_TOLERANCE, MAX_DISTANCE). bvh's prim i is world
 * triangle map[i] (i when map is NULL). Returns the world triangle, or RAY_NO_HIT; *h is
 * the hit and *inst its instance. r->tmin moves past hits that do not count; a mesh hit
 * beyond MAX_DISTANCE joins the mask (its farther hits are beyond too). */
static uint32_t next_hit(const render_scene *rs, const ray_bvh *bvh, const uint32_t *map,
                         ray_precise *r, const double *dir, inst_mask *mask, ray_hit *h,
                         uint32_t *inst, ray_counters *cnt) {
    for (;;) {
        if (!query_hit(rs, bvh, map, r, dir, h, cnt)) {
            return RAY_NO_HIT;
        }
        uint32_t t = map != NULL ? map[h->prim_idx] : h->prim_idx;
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

/* Whether, along r (window [r->tmin, r->tmax]), some mesh of bvh whose nearest hit
 * counts has that hit at depth >= from; *inst is the nearest such mesh. */
static bool first_mesh_from(const render_scene *rs, const ray_bvh *bvh, const uint32_t *map,
                            ray_precise r, const double *dir, double from, uint32_t *inst,
                            ray_counters *cnt) {
    inst_mask mask = {0};
    for (;;) {
        ray_hit h;
        uint32_t ii = 0;
        if (next_hit(rs, bvh, map, &r, dir, &mask, &h, &ii, cnt) == RAY_NO_HIT) {
            return false;
        }
        if ((double)h.t > from) {
            *inst = ii;
            return true;
        }
        if (!mask_add(&mask, ii)) {
            return false;
        }
    }
}

/* The same for an object small enough to be tested by a loop over its triangles. */
static bool first_mesh_from_loop(const render_scene *rs, const render__object *o,
                                 const ray_precise *r, const double *dir, double from,
                                 render_stats *st) {
    /* Each instance's nearest counting hit, then the window on those. */
    uint32_t inst[RENDER__OBJECT_LOOP_MAX];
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
            near[n++] = (double)h.t;
        } else if ((double)h.t < near[k]) {
            near[k] = (double)h.t;
        }
    }
    for (uint32_t k = 0; k < n; ++k) {
        if (near[k] > from) {
            return true;
        }
    }
    return false;
}

/* The cached object blocks: one of its meshes has its nearest hit at depth in
 * (MIN_ISECT_DEPTH, dist). */
static bool object_blocks(const render_scene *rs, uint32_t obj, ray_precise r, const double *dir,
                          render_stats *st) {
    const render__object *o = &rs->objects[obj];
    uint32_t ii = 0;
    if (o->all_casters) {
        return first_mesh_from(rs, rs->shadow_bvh, rs->shadow_map, r, dir, MIN_DEPTH, &ii,
                               &st->shadow);
    }
    if (o->bvh != NULL) {
        return first_mesh_from(rs, o->bvh, rs->obj_tris + o->first, r, dir, MIN_DEPTH, &ii,
                               &st->shadow);
    }
    return first_mesh_from_loop(rs, o, &r, dir, MIN_DEPTH, st);
}

/* Section 7: whether light l is blocked between p and the light at distance dist. The
 * shadow ray starts at p itself, in double (povray-rules.md). */
static bool shadowed(const render_scene *rs, worker *wk, uint32_t l, const double p[3],
                     const double dir[3], double dist) {
    if (rs->shadow_bvh == NULL) {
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
        if (object_blocks(rs, cached, r, dir, &wk->st)) {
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
    uint32_t ii = 0;
    if (!first_mesh_from(rs, rs->shadow_bvh, rs->shadow_map, r, dir, SHADOW_TOL, &ii,
                         &wk->st.shadow)) {
        return false;
    }
    wk->cache[l] = rs->s->instances[ii].object_idx;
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

/* Section 6 for the camera ray from o along unit d. */
static void trace_pixel(const render_scene *rs, worker *wk, const double o[3], const double d[3],
                        float out[3]) {
    const scene *s = rs->s;
    ray_precise r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = o[k];
        r.dir[k] = (float)d[k];
    }
    r.tmin = rs->depth_lo;
    r.tmax = rs->depth_hi;
    wk->st.primary_rays++;
    /* The nearest mesh whose own nearest hit is at MIN_ISECT_DEPTH or farther. */
    inst_mask mask = {0};
    ray_hit h;
    uint32_t ii = 0;
    uint32_t t = RAY_NO_HIT;
    while ((t = next_hit(rs, rs->camera_bvh, NULL, &r, d, &mask, &h, &ii, &wk->st.primary)) !=
               RAY_NO_HIT &&
           (double)h.t < MIN_DEPTH) {
        if (!mask_add(&mask, ii)) {
            t = RAY_NO_HIT;
            break;
        }
    }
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
    const scene_material *f = material_of(rs, t);
    double col[3];
    for (int k = 0; k < 3; ++k) {
        col[k] = f->pigment[k] * f->ambient[k] * s->ambient_light[k];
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
        if (cosl < EPS) {
            continue;
        }
        if (!li->shadowless && shadowed(rs, wk, l, p, lv, dist)) {
            continue;
        }
        double dif = f->diffuse * (f->brilliance == 1.0 ? cosl : pow(cosl, f->brilliance));
        for (int k = 0; k < 3; ++k) {
            col[k] += dif * f->pigment[k] * lc[k];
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
                    }
                }
            }
        }
    }
    for (int k = 0; k < 3; ++k) {
        out[k] = (float)col[k];
    }
}

static void render_block(job *jb, worker *wk, uint32_t b) {
    const scene_camera_view *cv = &jb->view;
    uint32_t bx = b % jb->blocks_x, by = b / jb->blocks_x;
    uint32_t x0 = bx * BLOCK, y0 = by * BLOCK;
    uint32_t x1 = x0 + BLOCK < jb->w ? x0 + BLOCK : jb->w;
    uint32_t y1 = y0 + BLOCK < jb->h ? y0 + BLOCK : jb->h;
    for (uint32_t l = 0; l < jb->rs->s->n_lights; ++l) {
        wk->cache[l] = NO_OBJECT; /* per block: the image must not depend on the threads */
    }
    for (uint32_t j = y0; j < y1; ++j) {
        /* POV-Ray's own operand order in POV-Ray mode (povray-rules.md section 8.7). */
        double sy = jb->rs->pov != NULL
                        ? (((double)jb->h - 1.0) - ((double)j - 0.5)) / (double)jb->h - 0.5
                        : 0.5 - ((double)j + 0.5) / (double)jb->h;
        for (uint32_t i = x0; i < x1; ++i) {
            double sx = ((double)i + 0.5) / (double)jb->w - 0.5;
            double d[3];
            for (int k = 0; k < 3; ++k) {
                d[k] = cv->direction[k] + sx * cv->right[k] + sy * cv->up[k];
            }
            if (jb->rs->pov != NULL) {
                double inv = 1.0 / sqrt(dot3(d, d));
                for (int k = 0; k < 3; ++k) {
                    d[k] *= inv;
                }
            } else {
                normalize3(d);
            }
            trace_pixel(jb->rs, wk, cv->location, d, jb->rgb + 3 * ((size_t)j * jb->w + i));
        }
    }
}

static void *worker_main(void *arg) {
    worker *wk = arg;
    job *jb = wk->jb;
    if (!wk->polls_cancel) {
        pthread_mutex_lock(&jb->gate_mu);
        jb->n_waiting++;
        pthread_cond_broadcast(&jb->gate_cv);
        while (!jb->open) {
            pthread_cond_wait(&jb->gate_cv, &jb->gate_mu);
        }
        pthread_mutex_unlock(&jb->gate_mu);
    }
    while (!atomic_load_explicit(&jb->stop, memory_order_relaxed)) {
        uint32_t b = atomic_fetch_add_explicit(&jb->next, 1u, memory_order_relaxed);
        if (b >= jb->n_blocks) {
            break;
        }
        render_block(jb, wk, b);
        if (wk->polls_cancel && jb->cancel != NULL && jb->cancel(jb->cancel_user)) {
            atomic_store_explicit(&jb->stop, true, memory_order_relaxed);
        }
    }
    wk->t_end = now_seconds();
    return NULL;
}

static void stats_add(render_stats *a, const render_stats *b) {
    a->primary_rays += b->primary_rays;
    a->primary_hits += b->primary_hits;
    a->shadow_rays += b->shadow_rays;
    a->shadow_blocked += b->shadow_blocked;
    a->cache_tests += b->cache_tests;
    a->cache_hits += b->cache_hits;
    a->primary.node_visits += b->primary.node_visits;
    a->primary.tri_tests += b->primary.tri_tests;
    a->shadow.node_visits += b->shadow.node_visits;
    a->shadow.tri_tests += b->shadow.tri_tests;
}

bo_status render_image(const render_scene *rs, const render_config *cfg, float *rgb,
                       render_stats *stats, bo_error *err) {
    render_config def;
    if (cfg == NULL) {
        render_config_defaults(&def);
        cfg = &def;
    }
    if (rs == NULL || rgb == NULL || cfg->width == 0 || cfg->height == 0 || cfg->n_threads == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "render: need a scene, a buffer, width, height and threads >= 1");
    }
    if (cfg->n_threads > MAX_THREADS || (uint64_t)cfg->width * cfg->height > UINT32_MAX) {
        return bo_error_set(err, BO_ERR_LIMIT, "render: %u threads, %u x %u pixels: too many",
                            cfg->n_threads, cfg->width, cfg->height);
    }
    job jb;
    memset(&jb, 0, sizeof jb);
    bo_status st = scene_camera_resolve(&rs->s->camera, &jb.view, err);
    if (st != BO_OK) {
        return st;
    }
    jb.rs = rs;
    jb.w = cfg->width;
    jb.h = cfg->height;
    jb.blocks_x = (jb.w + BLOCK - 1) / BLOCK;
    jb.n_blocks = jb.blocks_x * ((jb.h + BLOCK - 1) / BLOCK);
    jb.rgb = rgb;
    atomic_init(&jb.next, 0u);
    atomic_init(&jb.stop, false);
    jb.cancel = cfg->cancel;
    jb.cancel_user = cfg->cancel_user;
    uint32_t nw = cfg->n_threads;
    size_t nl = rs->s->n_lights > 0 ? rs->s->n_lights : 1;
    worker *w = calloc(nw, sizeof *w);
    uint32_t *caches = malloc((size_t)nw * nl * sizeof *caches);
    if (w == NULL || caches == NULL) {
        free(w);
        free(caches);
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for %u threads", nw);
    }
    for (uint32_t i = 0; i < nw; ++i) {
        w[i].jb = &jb;
        w[i].cache = caches + (size_t)i * nl;
    }
    w[0].polls_cancel = true;
    pthread_mutex_init(&jb.gate_mu, NULL);
    pthread_cond_init(&jb.gate_cv, NULL);
    uint32_t n_started = 0;
    for (uint32_t i = 1; i < nw; ++i) {
        w[i].started = pthread_create(&w[i].thread, NULL, worker_main, &w[i]) == 0;
        n_started += w[i].started ? 1u : 0u;
    }
    /* Every page of the image is touched once before the clock starts: first-touch page
     * faults are not rendering either (every pixel is written below). */
    memset(rgb, 0, (size_t)jb.w * jb.h * 3 * sizeof *rgb);
    pthread_mutex_lock(&jb.gate_mu);
    while (jb.n_waiting < n_started) {
        pthread_cond_wait(&jb.gate_cv, &jb.gate_mu);
    }
    double t0 = now_seconds();
    jb.open = true;
    pthread_cond_broadcast(&jb.gate_cv);
    pthread_mutex_unlock(&jb.gate_mu);
    worker_main(&w[0]);
    render_stats sum;
    memset(&sum, 0, sizeof sum);
    stats_add(&sum, &w[0].st);
    double t_end = w[0].t_end;
    for (uint32_t i = 1; i < nw; ++i) {
        if (w[i].started) {
            pthread_join(w[i].thread, NULL);
            t_end = w[i].t_end > t_end ? w[i].t_end : t_end;
        }
        stats_add(&sum, &w[i].st);
    }
    pthread_cond_destroy(&jb.gate_cv);
    pthread_mutex_destroy(&jb.gate_mu);
    free(caches);
    free(w);
    if (stats != NULL) {
        stats_add(stats, &sum);
        /* From the gate to the last thread's end: not the joins, not the set-up. */
        stats->trace_seconds = t_end - t0;
    }
    if (atomic_load(&jb.stop)) {
        return bo_error_set(err, BO_ERR_CANCELLED, "render: canceled");
    }
    return BO_OK;
}
