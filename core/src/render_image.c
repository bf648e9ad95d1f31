/* render_image and render_image_pixels: 32x32 blocks handed to threads, and
 * render_inspect_pixel: one pixel traced again with a record of its ray. */
#include "core/camera.h"
#include "core/render.h"
#include "render_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_THREADS 1024u

typedef struct job {
    const uint32_t *blocks; /* the blocks to render, n_blocks of them; NULL: 0..n_blocks-1 */
    uint32_t n_blocks;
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
    render__tracer tr;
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
        render__trace_block(&wk->tr, jb->blocks != NULL ? jb->blocks[b] : b, RENDER_NONE);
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

/* The checks every entry point shares, and the tracer's camera and image size. */
static bo_status tracer_init(const render_scene *rs, const render_config *cfg, float *rgb,
                             render__tracer *tr, bo_error *err) {
    if (rs == NULL || rgb == NULL || cfg->width == 0 || cfg->height == 0 || cfg->n_threads == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "render: need a scene, a buffer, width, height and threads >= 1");
    }
    if (cfg->n_threads > MAX_THREADS || (uint64_t)cfg->width * cfg->height > UINT32_MAX) {
        return bo_error_set(err, BO_ERR_LIMIT, "render: %u threads, %u x %u pixels: too many",
                            cfg->n_threads, cfg->width, cfg->height);
    }
    memset(tr, 0, sizeof *tr);
    bo_status st = scene_camera_resolve(&rs->s->camera, &tr->view, err);
    if (st != BO_OK) {
        return st;
    }
    tr->rs = rs;
    tr->w = cfg->width;
    tr->h = cfg->height;
    tr->blocks_x = (tr->w + RENDER__BLOCK - 1) / RENDER__BLOCK;
    tr->rgb = rgb;
    tr->n_blocks = tr->blocks_x * ((tr->h + RENDER__BLOCK - 1) / RENDER__BLOCK);
    return BO_OK;
}

/* The blocks of jb (all when jb->blocks is NULL) on cfg->n_threads threads. */
static bo_status run_blocks(const render__tracer *proto, const render_config *cfg, job *jb,
                            render_stats *stats, bo_error *err) {
    atomic_init(&jb->next, 0u);
    atomic_init(&jb->stop, false);
    jb->cancel = cfg->cancel;
    jb->cancel_user = cfg->cancel_user;
    uint32_t nw = cfg->n_threads;
    size_t nl = proto->rs->s->n_lights > 0 ? proto->rs->s->n_lights : 1;
    worker *w = calloc(nw, sizeof *w);
    uint32_t *caches = malloc((size_t)nw * nl * sizeof *caches);
    if (w == NULL || caches == NULL) {
        free(w);
        free(caches);
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for %u threads", nw);
    }
    for (size_t i = 0; i < (size_t)nw * nl; ++i) {
        caches[i] = UINT32_MAX; /* empty (render_trace.c's NO_OBJECT) */
    }
    for (uint32_t i = 0; i < nw; ++i) {
        w[i].jb = jb;
        w[i].tr = *proto;
        w[i].tr.cache = caches + (size_t)i * nl;
    }
    w[0].polls_cancel = true;
    pthread_mutex_init(&jb->gate_mu, NULL);
    pthread_cond_init(&jb->gate_cv, NULL);
    uint32_t n_started = 0;
    for (uint32_t i = 1; i < nw; ++i) {
        w[i].started = pthread_create(&w[i].thread, NULL, worker_main, &w[i]) == 0;
        n_started += w[i].started ? 1u : 0u;
    }
    pthread_mutex_lock(&jb->gate_mu);
    while (jb->n_waiting < n_started) {
        pthread_cond_wait(&jb->gate_cv, &jb->gate_mu);
    }
    double t0 = now_seconds();
    jb->open = true;
    pthread_cond_broadcast(&jb->gate_cv);
    pthread_mutex_unlock(&jb->gate_mu);
    worker_main(&w[0]);
    render_stats sum;
    memset(&sum, 0, sizeof sum);
    stats_add(&sum, &w[0].tr.st);
    double t_end = w[0].t_end;
    for (uint32_t i = 1; i < nw; ++i) {
        if (w[i].started) {
            pthread_join(w[i].thread, NULL);
            t_end = w[i].t_end > t_end ? w[i].t_end : t_end;
        }
        stats_add(&sum, &w[i].tr.st);
    }
    pthread_cond_destroy(&jb->gate_cv);
    pthread_mutex_destroy(&jb->gate_mu);
    free(caches);
    free(w);
    if (stats != NULL) {
        stats_add(stats, &sum);
        /* From the gate to the last thread's end: not the joins, not the set-up. */
        stats->trace_seconds = t_end - t0;
    }
    if (atomic_load(&jb->stop)) {
        return bo_error_set(err, BO_ERR_CANCELLED, "render: canceled");
    }
    return BO_OK;
}

static const render_config *or_defaults(const render_config *cfg, render_config *def) {
    if (cfg != NULL) {
        return cfg;
    }
    render_config_defaults(def);
    return def;
}

bo_status render_image(const render_scene *rs, const render_config *cfg, float *rgb,
                       render_stats *stats, bo_error *err) {
    render_config def;
    cfg = or_defaults(cfg, &def);
    render__tracer tr;
    bo_status st = tracer_init(rs, cfg, rgb, &tr, err);
    if (st != BO_OK) {
        return st;
    }
    /* Every page of the image is touched once before the clock starts: first-touch page
     * faults are not rendering either (every pixel is written). */
    memset(rgb, 0, (size_t)tr.w * tr.h * 3 * sizeof *rgb);
    job jb;
    memset(&jb, 0, sizeof jb);
    jb.n_blocks = tr.n_blocks;
    tr.keep_cache = cfg->povray_cache_order;
    render_config one;
    if (cfg->povray_cache_order) {
        one = *cfg;
        one.n_threads = 1; /* POV-Ray's one render thread, every block in order */
        cfg = &one;
    }
    return run_blocks(&tr, cfg, &jb, stats, err);
}

static uint32_t block_of(const render__tracer *tr, uint32_t px) {
    uint32_t x = px % tr->w, y = px / tr->w;
    return (y / RENDER__BLOCK) * tr->blocks_x + x / RENDER__BLOCK;
}

bo_status render_image_pixels(const render_scene *rs, const render_config *cfg,
                              const uint32_t *pixels, uint32_t n_pixels, float *rgb,
                              render_stats *stats, bo_error *err) {
    render_config def;
    cfg = or_defaults(cfg, &def);
    render__tracer tr;
    bo_status st = tracer_init(rs, cfg, rgb, &tr, err);
    if (st != BO_OK) {
        return st;
    }
    if (n_pixels > 0 && pixels == NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "render: %u pixels but no list", n_pixels);
    }
    uint32_t n_all = tr.n_blocks;
    bool *wanted = calloc(n_all, sizeof *wanted);
    uint32_t *blocks = malloc((size_t)n_all * sizeof *blocks);
    if (wanted == NULL || blocks == NULL) {
        free(wanted);
        free(blocks);
        return bo_error_set(err, BO_ERR_NOMEM, "render: out of memory for a block list");
    }
    st = BO_OK;
    for (uint32_t i = 0; i < n_pixels && st == BO_OK; ++i) {
        if (pixels[i] >= tr.w * tr.h) {
            st = bo_error_set(err, BO_ERR_INVALID_ARG, "render: pixel %u is outside %u x %u",
                              pixels[i], tr.w, tr.h);
        } else {
            wanted[block_of(&tr, pixels[i])] = true;
        }
    }
    job jb;
    memset(&jb, 0, sizeof jb);
    for (uint32_t b = 0; b < n_all; ++b) {
        if (wanted[b]) {
            blocks[jb.n_blocks++] = b;
        }
    }
    jb.blocks = blocks;
    if (st == BO_OK) {
        st = run_blocks(&tr, cfg, &jb, stats, err);
    }
    free(wanted);
    free(blocks);
    return st;
}

/* The checks of the one-pixel entry points. */
static bo_status check_pixel(const render_scene *rs, const render_config *cfg, uint32_t x,
                             uint32_t y, bo_error *err) {
    if (rs == NULL || x >= cfg->width || y >= cfg->height) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "render: pixel (%u, %u) is outside %u x %u",
                            x, y, cfg->width, cfg->height);
    }
    return BO_OK;
}

bo_status render_inspect_pixel(const render_scene *rs, const render_config *cfg, uint32_t x,
                               uint32_t y, render_pixel_probe *out, bo_error *err) {
    render_config def;
    cfg = or_defaults(cfg, &def);
    memset(out, 0, sizeof *out);
    bo_status st = check_pixel(rs, cfg, x, y, err);
    if (st != BO_OK) {
        return st;
    }
    uint32_t nl = rs->s->n_lights;
    /* The block's pixels before this one are traced too (their shadow cache decides
     * some pixels), into a scratch image of the rows up to this one. */
    float *rgb = malloc((size_t)cfg->width * (y + 1) * 3 * sizeof *rgb);
    uint32_t *cache = malloc((nl > 0 ? nl : 1) * sizeof *cache);
    out->lights = calloc(nl > 0 ? nl : 1, sizeof *out->lights);
    if (rgb == NULL || cache == NULL || out->lights == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "render: out of memory to inspect a pixel");
    }
    render__tracer tr;
    if (st == BO_OK) {
        render_config one = *cfg;
        one.n_threads = 1;
        st = tracer_init(rs, &one, rgb, &tr, err);
    }
    if (st == BO_OK) {
        out->n_lights = nl;
        out->x = x;
        out->y = y;
        for (uint32_t l = 0; l < nl; ++l) {
            render_light_probe *lp = &out->lights[l];
            lp->blocker_object = lp->blocker_instance = lp->blocker_triangle = RENDER_NONE;
        }
        out->triangle = out->instance = out->object = out->mesh = out->mesh_triangle = RENDER_NONE;
        tr.cache = cache;
        tr.probe = out;
        uint32_t px = y * cfg->width + x;
        render__trace_block(&tr, block_of(&tr, px), px);
        memcpy(out->rgb, tr.rgb + 3 * (size_t)px, sizeof out->rgb);
    }
    free(rgb);
    free(cache);
    if (st != BO_OK) {
        render_pixel_probe_release(out);
    }
    return st;
}

bo_status render_pixel_ties(const render_scene *rs, const render_config *cfg, uint32_t x,
                            uint32_t y, uint32_t *n, bo_error *err) {
    render_config def;
    cfg = or_defaults(cfg, &def);
    *n = 0;
    float unused[3];
    render__tracer tr;
    bo_status st = check_pixel(rs, cfg, x, y, err);
    st = st == BO_OK ? tracer_init(rs, cfg, unused, &tr, err) : st;
    if (st == BO_OK) {
        *n = render__camera_ties(&tr, x, y);
    }
    return st;
}

void render_pixel_probe_release(render_pixel_probe *p) {
    if (p != NULL) {
        free(p->lights);
        p->lights = NULL;
        p->n_lights = 0;
    }
}
