/* Embree 3 side of the raycaster benchmark (see bench_embree.h). */
#include "bench_embree.h"

#include <embree3/rtcore.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define CHUNK 256u /* rays per work item, a multiple of 64 (whole 8x8 tiles) */

struct bench_embree {
    RTCDevice device;
    RTCScene scene;
    double build_seconds;
};

static double wall_now(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

bench_embree *bench_embree_create(const mesh *m, int high, char *msg, size_t msg_cap) {
    bench_embree *e = calloc(1, sizeof *e);
    if (!e) {
        snprintf(msg, msg_cap, "out of memory");
        return NULL;
    }
    e->device = rtcNewDevice(NULL);
    if (!e->device) {
        snprintf(msg, msg_cap, "rtcNewDevice failed (error %d)", (int)rtcGetDeviceError(NULL));
        free(e);
        return NULL;
    }
    e->scene = rtcNewScene(e->device);
    rtcSetSceneBuildQuality(e->scene, high ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM);
    RTCGeometry g = rtcNewGeometry(e->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    uint32_t nv = mesh_n_vertices(m), nt = mesh_n_triangles(m);
    float *vb = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                        3 * sizeof(float), nv);
    unsigned *ib = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                           3 * sizeof(unsigned), nt);
    if (!vb || !ib) {
        snprintf(msg, msg_cap, "rtcSetNewGeometryBuffer failed (error %d)",
                 (int)rtcGetDeviceError(e->device));
        rtcReleaseGeometry(g);
        bench_embree_destroy(e);
        return NULL;
    }
    memcpy(vb, mesh_positions(m), sizeof(float) * 3 * nv);
    memcpy(ib, mesh_indices(m), sizeof(unsigned) * 3 * nt);
    rtcCommitGeometry(g);
    rtcAttachGeometry(e->scene, g);
    rtcReleaseGeometry(g);
    double t0 = wall_now();
    rtcCommitScene(e->scene);
    e->build_seconds = wall_now() - t0;
    enum RTCError err = rtcGetDeviceError(e->device);
    if (err != RTC_ERROR_NONE) {
        snprintf(msg, msg_cap, "building the Embree scene failed (error %d)", (int)err);
        bench_embree_destroy(e);
        return NULL;
    }
    return e;
}

double bench_embree_build_seconds(const bench_embree *e) {
    return e ? e->build_seconds : 0.0;
}

void bench_embree_destroy(bench_embree *e) {
    if (e) {
        if (e->scene) {
            rtcReleaseScene(e->scene);
        }
        if (e->device) {
            rtcReleaseDevice(e->device);
        }
        free(e);
    }
}

typedef struct par {
    size_t n_items;
    void (*fn)(void *, size_t);
    void *ctx;
    atomic_size_t next;
} par;

static void *par_main(void *arg) {
    par *p = arg;
    for (;;) {
        size_t i = atomic_fetch_add_explicit(&p->next, 1, memory_order_relaxed);
        if (i >= p->n_items) {
            return NULL;
        }
        p->fn(p->ctx, i);
    }
}

void bench_parallel(size_t n_items, uint32_t n_threads, void (*fn)(void *, size_t), void *ctx) {
    par p = {n_items, fn, ctx, 0};
    atomic_init(&p.next, 0);
    pthread_t th[64];
    uint32_t started = 0;
    for (uint32_t i = 1; i < n_threads && i < 64; ++i) {
        if (pthread_create(&th[started], NULL, par_main, &p) == 0) {
            ++started;
        }
    }
    par_main(&p);
    for (uint32_t i = 0; i < started; ++i) {
        pthread_join(th[i], NULL);
    }
}

typedef struct job {
    bench_embree *e;
    const ray *rays;
    size_t n;
    int width;
    int flags;
    ray_hit *hits;
    uint8_t *occluded;
} job;

static void set_ray1(struct RTCRay *r, const ray *q) {
    r->org_x = q->org[0];
    r->org_y = q->org[1];
    r->org_z = q->org[2];
    r->tnear = q->tmin;
    r->dir_x = q->dir[0];
    r->dir_y = q->dir[1];
    r->dir_z = q->dir[2];
    r->time = 0.0f;
    r->tfar = q->tmax;
    r->mask = UINT32_MAX;
    r->id = 0;
    r->flags = 0;
}

static void set_ray8(struct RTCRay8 *r, int lane, const ray *q) {
    r->org_x[lane] = q->org[0];
    r->org_y[lane] = q->org[1];
    r->org_z[lane] = q->org[2];
    r->tnear[lane] = q->tmin;
    r->dir_x[lane] = q->dir[0];
    r->dir_y[lane] = q->dir[1];
    r->dir_z[lane] = q->dir[2];
    r->time[lane] = 0.0f;
    r->tfar[lane] = q->tmax;
    r->mask[lane] = UINT32_MAX;
    r->id[lane] = 0;
    r->flags[lane] = 0;
}

static void record_hit(ray_hit *h, float t, float u, float v, unsigned geom, unsigned prim) {
    if (geom == RTC_INVALID_GEOMETRY_ID) {
        h->t = INFINITY;
        h->u = h->v = 0.0f;
        h->prim_idx = RAY_NO_HIT;
    } else {
        h->t = t;
        h->u = u;
        h->v = v;
        h->prim_idx = prim;
    }
}

/* The ray of lane l in the group of 8 starting at i (a multiple of 8). */
static size_t lane_index(const job *j, size_t i, int l) {
    if (!(j->flags & BENCH_EMBREE_BLOCK4X2)) {
        return i + (size_t)l;
    }
    /* Group k of its 8x8 tile is the 4x2 block at column 4 (k % 2), rows 2 (k / 2). */
    size_t base = i & ~(size_t)63, k = (i & 63) >> 3;
    return base + (2 * (k >> 1) + ((size_t)l >> 2)) * 8 + 4 * (k & 1) + ((size_t)l & 3);
}

static void init_context(const job *j, struct RTCIntersectContext *ic) {
    rtcInitIntersectContext(ic);
    if (j->width == 8 && (j->flags & BENCH_EMBREE_COHERENT)) {
        ic->flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    }
}

static void intersect_item(void *ctx, size_t item) {
    job *j = ctx;
    size_t begin = item * CHUNK, end = begin + CHUNK < j->n ? begin + CHUNK : j->n;
    struct RTCIntersectContext ic;
    init_context(j, &ic);
    if (j->width == 1) {
        for (size_t i = begin; i < end; ++i) {
            struct RTCRayHit rh;
            set_ray1(&rh.ray, &j->rays[i]);
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(j->e->scene, &ic, &rh);
            record_hit(&j->hits[i], rh.ray.tfar, rh.hit.u, rh.hit.v, rh.hit.geomID, rh.hit.primID);
        }
        return;
    }
    for (size_t i = begin; i < end; i += 8) {
        struct RTCRayHit8 rh;
        RTC_ALIGN(32) int valid[8];
        size_t idx[8];
        for (int l = 0; l < 8; ++l) {
            valid[l] = i + (size_t)l < end ? -1 : 0;
            idx[l] = valid[l] ? lane_index(j, i, l) : i;
            set_ray8(&rh.ray, l, &j->rays[idx[l]]);
            rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect8(valid, j->e->scene, &ic, &rh);
        for (int l = 0; l < 8 && valid[l]; ++l) {
            record_hit(&j->hits[idx[l]], rh.ray.tfar[l], rh.hit.u[l], rh.hit.v[l],
                       rh.hit.geomID[l], rh.hit.primID[l]);
        }
    }
}

static void occluded_item(void *ctx, size_t item) {
    job *j = ctx;
    size_t begin = item * CHUNK, end = begin + CHUNK < j->n ? begin + CHUNK : j->n;
    struct RTCIntersectContext ic;
    init_context(j, &ic);
    if (j->width == 1) {
        for (size_t i = begin; i < end; ++i) {
            struct RTCRay r;
            set_ray1(&r, &j->rays[i]);
            rtcOccluded1(j->e->scene, &ic, &r);
            j->occluded[i] = r.tfar == -INFINITY;
        }
        return;
    }
    for (size_t i = begin; i < end; i += 8) {
        struct RTCRay8 r;
        RTC_ALIGN(32) int valid[8];
        size_t idx[8];
        for (int l = 0; l < 8; ++l) {
            valid[l] = i + (size_t)l < end ? -1 : 0;
            idx[l] = valid[l] ? lane_index(j, i, l) : i;
            set_ray8(&r, l, &j->rays[idx[l]]);
        }
        rtcOccluded8(valid, j->e->scene, &ic, &r);
        for (int l = 0; l < 8 && valid[l]; ++l) {
            j->occluded[idx[l]] = r.tfar[l] == -INFINITY;
        }
    }
}

/* The 4x2 grouping needs whole tiles; otherwise the rows of 8 are used. */
static int effective_flags(int flags, size_t n) {
    return n % 64 == 0 ? flags : flags & ~BENCH_EMBREE_BLOCK4X2;
}

void bench_embree_intersect(bench_embree *e, const ray *rays, size_t n, int width, int flags,
                            uint32_t n_threads, ray_hit *hits) {
    job j = {e, rays, n, width, effective_flags(flags, n), hits, NULL};
    bench_parallel((n + CHUNK - 1) / CHUNK, n_threads, intersect_item, &j);
}

void bench_embree_occluded(bench_embree *e, const ray *rays, size_t n, int width, int flags,
                           uint32_t n_threads, uint8_t *occluded) {
    job j = {e, rays, n, width, effective_flags(flags, n), NULL, occluded};
    bench_parallel((n + CHUNK - 1) / CHUNK, n_threads, occluded_item, &j);
}
