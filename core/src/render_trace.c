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
} job;

typedef struct worker {
    job *jb;
    uint32_t *cache; /* per light: last blocking object, NO_OBJECT when empty */
    render_stats st;
    pthread_t thread;
    bool started;
    bool polls_cancel; /* the calling thread: the only one that asks cancel */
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

/* The closest hit of r on the shadow-casting triangles of `bvh` (prim i = map[i], or i
 * when map is NULL) other than triangle `self`, the one the shadow ray starts on: rays are
 * float, so the start point is off that triangle's plane by up to half a float step
 * (3e-5 at 1,000 units), which POV-Ray, computing in double from a point on the plane,
 * never sees. Returns the world triangle, or RAY_NO_HIT. */
static uint32_t closest_other(const ray_bvh *bvh, const uint32_t *map, ray r, uint32_t self,
                              ray_counters *cnt) {
    for (int tries = 0; tries < 4; ++tries) {
        ray_hit h;
        if (!ray_bvh_intersect(bvh, &r, &h, cnt)) {
            return RAY_NO_HIT;
        }
        uint32_t t = map != NULL ? map[h.prim_idx] : h.prim_idx;
        if (t != self) {
            return t;
        }
        r.tmin = nextafterf(h.t, INFINITY);
        if (!(r.tmin <= r.tmax)) {
            return RAY_NO_HIT;
        }
    }
    return RAY_NO_HIT;
}

/* The cached object has a hit at depth in [1e-4, dist) (other than on `self`). */
static bool object_blocks(const render_scene *rs, uint32_t obj, const ray *r, uint32_t self,
                          render_stats *st) {
    const render__object *o = &rs->objects[obj];
    if (o->all_casters) {
        return closest_other(rs->shadow_bvh, rs->shadow_map, *r, self, &st->shadow) != RAY_NO_HIT;
    }
    if (o->bvh != NULL) {
        return closest_other(o->bvh, rs->obj_tris + o->first, *r, self, &st->shadow) != RAY_NO_HIT;
    }
    for (uint32_t i = 0; i < o->count; ++i) {
        uint32_t t = rs->obj_tris[o->first + i];
        if (t == self) {
            continue;
        }
        const float *c = render__corners(rs, t);
        ray_hit h;
        st->shadow.tri_tests++;
        if (c == NULL) {
            continue; /* degenerate: ray_triangle_intersect never hits it */
        }
        if (ray_triangle_intersect(r, c, c + 3, c + 6, &h) && h.t >= r->tmin && h.t <= r->tmax) {
            return true;
        }
    }
    return false;
}

/* Section 7: whether light l is blocked between p and the light at distance dist. */
static bool shadowed(const render_scene *rs, worker *wk, uint32_t l, const double p[3],
                     const double dir[3], double dist, uint32_t self) {
    ray r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = (float)p[k];
        r.dir[k] = (float)dir[k];
    }
    if (rs->shadow_bvh == NULL) {
        return false; /* nothing casts */
    }
    uint32_t cached = wk->cache[l];
    if (cached != NO_OBJECT) {
        r.tmin = (float)MIN_DEPTH;
        r.tmax = nextafterf((float)dist, 0.0f);
        wk->st.cache_tests++;
        if (object_blocks(rs, cached, &r, self, &wk->st)) {
            wk->st.cache_hits++;
            wk->st.shadow_blocked++;
            return true;
        }
    }
    r.tmin = nextafterf((float)SHADOW_TOL, INFINITY);
    r.tmax = nextafterf((float)(dist - SHADOW_TOL), 0.0f);
    wk->st.shadow_rays++;
    if (!(r.tmax >= r.tmin)) {
        return false;
    }
    uint32_t t = closest_other(rs->shadow_bvh, rs->shadow_map, r, self, &wk->st.shadow);
    if (t == RAY_NO_HIT) {
        return false;
    }
    wk->cache[l] = rs->s->instances[render__instance_of(rs, t)].object_idx;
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
    ray r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = (float)o[k];
        r.dir[k] = (float)d[k];
    }
    r.tmin = (float)MIN_DEPTH;
    r.tmax = INFINITY;
    ray_hit h;
    wk->st.primary_rays++;
    if (!ray_bvh_intersect(rs->camera_bvh, &r, &h, &wk->st.primary)) {
        for (int k = 0; k < 3; ++k) {
            out[k] = s->has_background ? (float)s->background[k] : 0.0f;
        }
        return;
    }
    wk->st.primary_hits++;
    uint32_t t = h.prim_idx;
    /* The hit point, in double, on the plane of the world triangle (hit, so not
     * degenerate: it has its corners). */
    const float *c = render__corners(rs, t);
    double e1[3], e2[3], gn[3], rel[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)c[3 + k] - (double)c[k];
        e2[k] = (double)c[6 + k] - (double)c[k];
        rel[k] = (double)c[k] - o[k];
    }
    cross3(e1, e2, gn);
    double nd = dot3(gn, d);
    double depth = (double)h.t;
    if (fabs(nd) > 0.0) {
        double td = dot3(gn, rel) / nd;
        if (isfinite(td) && td > 0.0) {
            depth = td;
        }
    }
    double p[3];
    for (int k = 0; k < 3; ++k) {
        p[k] = o[k] + depth * d[k];
    }
    double n[3];
    shading_normal(rs, t, (double)h.u, (double)h.v, n);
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
            lv[k] = (li->position[k] - rs->base[k]) - p[k];
        }
        double dist = sqrt(dot3(lv, lv));
        for (int k = 0; k < 3; ++k) {
            lv[k] /= dist;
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
        if (!li->shadowless && shadowed(rs, wk, l, p, lv, dist, t)) {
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
        double sy = 0.5 - ((double)j + 0.5) / (double)jb->h;
        for (uint32_t i = x0; i < x1; ++i) {
            double sx = ((double)i + 0.5) / (double)jb->w - 0.5;
            double d[3];
            for (int k = 0; k < 3; ++k) {
                d[k] = cv->direction[k] + sx * cv->right[k] + sy * cv->up[k];
            }
            normalize3(d);
            trace_pixel(jb->rs, wk, cv->location, d, jb->rgb + 3 * ((size_t)j * jb->w + i));
        }
    }
}

static void *worker_main(void *arg) {
    worker *wk = arg;
    job *jb = wk->jb;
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
    double t0 = now_seconds();
    job jb;
    memset(&jb, 0, sizeof jb);
    bo_status st = scene_camera_resolve(&rs->s->camera, &jb.view, err);
    if (st != BO_OK) {
        return st;
    }
    for (int k = 0; k < 3; ++k) {
        jb.view.location[k] -= rs->base[k]; /* rays in the moved frame of render_rebase.c */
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
    for (uint32_t i = 1; i < nw; ++i) {
        w[i].started = pthread_create(&w[i].thread, NULL, worker_main, &w[i]) == 0;
    }
    worker_main(&w[0]);
    render_stats sum;
    memset(&sum, 0, sizeof sum);
    stats_add(&sum, &w[0].st);
    for (uint32_t i = 1; i < nw; ++i) {
        if (w[i].started) {
            pthread_join(w[i].thread, NULL);
        }
        stats_add(&sum, &w[i].st);
    }
    free(caches);
    free(w);
    if (stats != NULL) {
        stats_add(stats, &sum);
        stats->trace_seconds = now_seconds() - t0;
    }
    if (atomic_load(&jb.stop)) {
        return bo_error_set(err, BO_ERR_CANCELLED, "render: canceled");
    }
    return BO_OK;
}
