/* The benchmark's rays as a ray sample, and the checkpoint hook (see bench_judge.h).
 *
 * The sample is every stride-th pixel (stride/2, stride/2 + stride, ...) of the very
 * camera the bench traces: bench_camera_basis gives its frame, and POV-Ray's pinhole
 * (camera.h: D = direction + x0 right + y0 up, x0 = (i + 0.5)/W - 0.5) is the bench's
 * formula with right = 2 tx u and up = 2 ty v. What still differs from the bench's own
 * rays at those pixels (bench_judge_count_ref measures it, the JSON reports both):
 * - camera rays start at t = 1e-4 (the bench's at 0): a surface within 1e-4 of the
 *   camera is missed by the sample and hit by the bench;
 * - the direction is computed in another order of the same double operations, so it
 *   may differ in the last float bit, which moves a hit only on an edge;
 * - shadow rays go only to a light on the side of the hit triangle the camera ray came
 *   from; the bench traces one from every hit, so the sample has fewer (about the
 *   back-facing share of the hits);
 * - one light, the bench's (bench_light), colour white.
 * The sample is priced on the renderer's 8-wide flattened copy of the tree (ray_sample.h),
 * the layout the bench's frame is timed on: its cost is a model of that time, which
 * bench/optimizer.py checks. */
#include "bench_judge.h"

#include "bench_rays.h"
#include "core/cost.h"
#include "core/scene.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

struct bench_judge {
    bench_objective objective;
    const mesh *m;
    const bvh_collapse_config *cc;
    uint32_t w, h, stride, n_threads;
    ray_sample *sample;
    bvh_end_points ends;
    double sample_seconds, checkpoint_seconds;
    bench_checkpoint *ckpt;
    uint32_t n_ckpt, cap_ckpt;
    bvh_tree *best; /* RAYS: the cheapest checkpoint so far, collapsed */
    double best_total;
    uint32_t best_batch;
    bo_status ck_status;
    bo_error ck_err;
};

static double wall_now(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

const char *bench_objective_name(bench_objective o) {
    switch (o) {
        case BENCH_OBJECTIVE_SAH_EP:
            return "sah-ep";
        case BENCH_OBJECTIVE_RAYS:
            return "rays";
        case BENCH_OBJECTIVE_SAH:
        default:
            return "sah";
    }
}

bool bench_objective_parse(const char *name, bench_objective *out) {
    static const bench_objective all[] = {BENCH_OBJECTIVE_SAH, BENCH_OBJECTIVE_SAH_EP,
                                          BENCH_OBJECTIVE_RAYS};
    for (size_t k = 0; k < sizeof all / sizeof all[0]; ++k) {
        if (strcmp(name, bench_objective_name(all[k])) == 0) {
            *out = all[k];
            return true;
        }
    }
    return false;
}

/* A scene holding only the bench's camera and light (the sample reads nothing else). */
static bo_status bench_scene(const mesh *m, uint32_t w, uint32_t h, scene **out, bo_error *err) {
    scene *s = NULL;
    bo_status st = scene_create(&s, err);
    if (st != BO_OK) {
        return st;
    }
    aabb bounds = mesh_bounds(m);
    bench_camera cam;
    bench_camera_basis(&bounds, w, h, &cam);
    for (int k = 0; k < 3; ++k) {
        s->camera.location[k] = cam.org[k];
        s->camera.direction[k] = cam.dir[k];
        s->camera.right[k] = 2.0 * cam.tx * cam.u[k];
        s->camera.up[k] = 2.0 * cam.ty * cam.v[k];
    }
    s->camera.has_angle = false;
    s->camera.has_look_at = false;
    s->has_camera = true;
    float lp[3];
    bench_light(&bounds, lp);
    scene_light light;
    memset(&light, 0, sizeof light);
    for (int k = 0; k < 3; ++k) {
        light.position[k] = (double)lp[k];
        light.colour[k] = 1.0;
    }
    st = scene_add_light(s, &light, err);
    if (st != BO_OK) {
        scene_destroy(s);
        return st;
    }
    *out = s;
    return BO_OK;
}

bo_status bench_judge_create(const mesh *m, const bvh_tree *start, bench_objective objective,
                             uint32_t w, uint32_t h, uint32_t stride, uint32_t n_threads,
                             const bvh_collapse_config *cc, bench_judge **out, bo_error *err) {
    *out = NULL;
    bench_judge *j = calloc(1, sizeof *j);
    if (!j) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the ray sample");
    }
    j->objective = objective;
    j->m = m;
    j->cc = cc;
    j->w = w;
    j->h = h;
    j->stride = stride;
    j->n_threads = n_threads;
    j->best_total = (double)INFINITY;
    bo_error_clear(&j->ck_err);
    scene *s = NULL;
    bo_status st = bench_scene(m, w, h, &s, err);
    if (st == BO_OK) {
        ray_sample_config rc;
        ray_sample_config_defaults(&rc);
        rc.width = w;
        rc.height = h;
        rc.stride = stride;
        rc.n_threads = n_threads;
        double t0 = wall_now();
        st = ray_sample_create(s, m, start, &rc, &j->sample, err);
        j->sample_seconds = wall_now() - t0;
    }
    scene_destroy(s);
    if (st != BO_OK) {
        bench_judge_destroy(j);
        return st;
    }
    ray_sample_end_points(j->sample, &j->ends.xyz, &j->ends.weight, &j->ends.n);
    *out = j;
    return BO_OK;
}

void bench_judge_destroy(bench_judge *j) {
    if (!j) {
        return;
    }
    ray_sample_destroy(j->sample);
    bvh_destroy(j->best);
    free(j->ckpt);
    free(j);
}

bo_status bench_judge_price(const bench_judge *j, const bvh_tree *tree, ray_sample_cost *out,
                            bo_error *err) {
    return ray_sample_cost_of(j->sample, tree, j->m, &j->cc->cost, j->n_threads, out, err);
}

/* Prices a collapsed copy of the tree; keeps the copy when it is the cheapest (RAYS). */
static bo_status price_checkpoint(bench_judge *j, const bvh_tree *tree, bench_checkpoint *c,
                                  bo_error *err) {
    bvh_tree *copy = NULL;
    bo_status st = bvh_clone(tree, &copy, err);
    if (st == BO_OK) {
        st = bvh_collapse(copy, j->cc, err);
    }
    ray_sample_cost rc;
    if (st == BO_OK) {
        st = bench_judge_price(j, copy, &rc, err);
    }
    if (st == BO_OK) {
        c->sah_collapsed = bvh_cost_sah(copy, &j->cc->cost);
        c->primary = rc.primary;
        c->shadow = rc.shadow;
        c->total = rc.total;
        if (j->objective == BENCH_OBJECTIVE_RAYS && rc.total <= j->best_total) {
            bvh_destroy(j->best);
            j->best = copy;
            j->best_total = rc.total;
            j->best_batch = c->batch;
            copy = NULL;
        }
    }
    bvh_destroy(copy);
    return st;
}

static bool on_checkpoint(void *user, const bvh_tree *tree, uint32_t batch, double seconds,
                          double value[2]) {
    bench_judge *j = user;
    double t0 = wall_now();
    if (j->n_ckpt == j->cap_ckpt) {
        uint32_t cap = j->cap_ckpt ? 2 * j->cap_ckpt : 32;
        bench_checkpoint *p = realloc(j->ckpt, sizeof *p * cap);
        if (!p) {
            j->ck_status = bo_error_set(&j->ck_err, BO_ERR_NOMEM, "out of memory for checkpoints");
            return false;
        }
        j->ckpt = p;
        j->cap_ckpt = cap;
    }
    bench_checkpoint *c = &j->ckpt[j->n_ckpt];
    memset(c, 0, sizeof *c);
    c->batch = batch;
    c->seconds = seconds;
    bo_status st = price_checkpoint(j, tree, c, &j->ck_err);
    j->checkpoint_seconds += wall_now() - t0;
    if (st != BO_OK) {
        j->ck_status = st;
        return false;
    }
    ++j->n_ckpt;
    value[0] = c->primary;
    value[1] = c->shadow;
    return true;
}

void bench_judge_attach(bench_judge *j, bvh_optimize_config *oc) {
    oc->checkpoint = on_checkpoint;
    oc->checkpoint_user = j;
    oc->objective = BVH_OBJECTIVE_SAH;
    if (j->objective == BENCH_OBJECTIVE_SAH_EP) {
        oc->objective = BVH_OBJECTIVE_SAH_EP;
        oc->end_points = &j->ends;
    }
}

bo_status bench_judge_checkpoint_status(const bench_judge *j, const bo_error **err) {
    *err = &j->ck_err;
    return j->ck_status;
}

bvh_tree *bench_judge_take_best(bench_judge *j, uint32_t *batch) {
    bvh_tree *t = j->best;
    *batch = j->best_batch;
    j->best = NULL;
    return t;
}

void bench_judge_count_ref(const bench_judge *j, const ray *primary, const ray_hit *ref,
                           const float light[3], uint32_t *hits, uint32_t *shadow) {
    *hits = *shadow = 0;
    uint32_t first = j->stride / 2;
    for (uint32_t y = first; y < j->h; y += j->stride) {
        for (uint32_t x = first; x < j->w; x += j->stride) {
            size_t i = bench_pixel_index(j->w, x, y);
            if (ref[i].prim_idx == RAY_NO_HIT) {
                continue;
            }
            ++*hits;
            double d2 = 0.0;
            for (int k = 0; k < 3; ++k) {
                double p = (double)primary[i].org[k] + (double)ref[i].t * (double)primary[i].dir[k];
                d2 += ((double)light[k] - p) * ((double)light[k] - p);
            }
            *shadow += sqrt(d2) > 2e-3;
        }
    }
}

const ray_sample *bench_judge_sample(const bench_judge *j) {
    return j->sample;
}

double bench_judge_sample_seconds(const bench_judge *j) {
    return j->sample_seconds;
}

double bench_judge_checkpoint_seconds(const bench_judge *j) {
    return j->checkpoint_seconds;
}

const bench_checkpoint *bench_judge_checkpoints(const bench_judge *j, uint32_t *n) {
    *n = j->n_ckpt;
    return j->ckpt;
}

/* A JSON number, null for NaN and infinities. */
static void num(FILE *f, double v) {
    if (isfinite(v)) {
        fprintf(f, "%.6g", v);
    } else {
        fputs("null", f);
    }
}

static void print_tree(FILE *f, const char *key, double sah, const ray_sample_cost *c) {
    fprintf(f,
            " \"%s\": {\"sah\": %.4f, \"ray_cost\": {\"primary\": %.4f, \"shadow\": %.4f, "
            "\"total\": %.4f}},\n",
            key, sah, c->primary, c->shadow, c->total);
}

/* The trace point of `batch` (the last one when several have it), or NULL. */
static const bvh_trace_point *trace_at(const bvh_trace *trace, uint32_t batch) {
    if (!trace) {
        return NULL;
    }
    const bvh_trace_point *p = bvh_trace_points(trace), *found = NULL;
    for (uint32_t i = 0; i < bvh_trace_count(trace); ++i) {
        found = p[i].batch == batch ? &p[i] : found;
    }
    return found;
}

#define TRACE_POINTS 256

void bench_judge_print_json(FILE *f, const bench_judge *j, const bench_judge_report *r) {
    const ray_sample *rs = j->sample;
    fprintf(f, " \"objective\": \"%s\",\n", bench_objective_name(j->objective));
    fprintf(f,
            " \"sample\": {\"width\": %u, \"height\": %u, \"stride\": %u, \"primary_rays\": %u, "
            "\"hits\": %u, \"shadow_rays\": %u, \"end_points\": %u, \"bench_hits\": %u, "
            "\"bench_shadow_rays\": %u, \"seconds\": %.4f},\n",
            j->w, j->h, j->stride, ray_sample_primary_count(rs), ray_sample_hit_count(rs),
            ray_sample_shadow_count(rs), j->ends.n, r->ref_hits, r->ref_shadow, j->sample_seconds);
    print_tree(f, "start_tree", r->sah_start, &r->start);
    print_tree(f, "optimized_tree", r->sah_opt, &r->opt);
    /* "Never slower": the start tree only when the sample prices it strictly lower. */
    fprintf(f, " \"tree_used\": \"%s\", \"kept_checkpoint\": ",
            r->start.total < r->opt.total ? "start" : "optimized");
    if (r->have_kept) {
        fprintf(f, "%u,\n", r->kept_batch);
    } else {
        fprintf(f, "null,\n");
    }
    if (r->res) {
        const bvh_optimize_result *o = r->res;
        fprintf(f,
                " \"optimizer\": {\"batches\": %u, \"seconds\": %.4f, \"stop_reason\": \"%s\", "
                "\"cost_before\": %.4f, \"cost_after\": %.4f, \"collapsed_before\": %.4f, "
                "\"collapsed_after\": %.4f, \"measure_before\": %.4f, \"measure_after\": %.4f},\n",
                o->batches, o->seconds, bvh_stop_reason_name(o->stop_reason), o->cost_before,
                o->cost_after, o->collapsed_before, o->collapsed_after, o->measure_before,
                o->measure_after);
    } else {
        fprintf(f, " \"optimizer\": null,\n");
    }
    fprintf(f, " \"checkpoint_seconds\": %.4f, \"checkpoints\": [", j->checkpoint_seconds);
    for (uint32_t i = 0; i < j->n_ckpt; ++i) {
        const bench_checkpoint *c = &j->ckpt[i];
        const bvh_trace_point *p = trace_at(r->trace, c->batch);
        fprintf(f, "%s\n  {\"batch\": %u, \"seconds\": %.6f, \"sah_collapsed\": %.4f, ",
                i ? "," : "", c->batch, c->seconds, c->sah_collapsed);
        fprintf(f, "\"trace_cost\": ");
        num(f, p ? p->cost : (double)NAN);
        fprintf(f, ", \"trace_collapsed_cost\": ");
        num(f, p ? p->collapsed_cost : (double)NAN);
        fprintf(f,
                ", \"ray_cost_primary\": %.4f, \"ray_cost_shadow\": %.4f, "
                "\"ray_cost_total\": %.4f}",
                c->primary, c->shadow, c->total);
    }
    /* The run's cost over time: [batch, seconds, cost, collapsed_cost], at most
     * TRACE_POINTS of them (bvh_trace_decimate). */
    fprintf(f, "],\n \"trace\": [");
    static bvh_trace_point pts[TRACE_POINTS];
    uint32_t n = r->trace && bvh_trace_count(r->trace) > 0
                     ? bvh_trace_decimate(r->trace, TRACE_POINTS, pts)
                     : 0;
    for (uint32_t i = 0; i < n; ++i) {
        fprintf(f, "%s[%u, %.6f, ", i ? ", " : "", pts[i].batch, pts[i].seconds);
        num(f, pts[i].cost);
        fputs(", ", f);
        num(f, pts[i].collapsed_cost);
        fputs("]", f);
    }
    fprintf(f, "],\n");
}
