/* raycast_bench: Mrays/s of bvhopt's raycaster (start tree, by default sweep SAH, and the
 * optimized tree) and of
 * Embree 3 (rtcIntersect1/rtcOccluded1 and the 8-wide packets) on the same rays, in the
 * same run, on 1 and 2 threads; plus hit agreement. Prints one JSON object on stdout.
 *
 *   raycast_bench MESH [--width 1024] [--height 768] [--threads 1,2] [--runs 5]
 *                      [--optimize-seconds 60] [--embree-quality medium|high]
 *                      [--node-width 4|2] [--no-embree] [--cpu-clock]
 *                      [--start median|sweep|binned]
 * The JSON keys say "sweep" for the start tree whatever --start is; "start" names it. */
#include "bench_embree.h"
#include "bench_rays.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "core/optimize.h"
#include "core/raycast.h"
#include "scenes/mesh_import.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_RUNS    15
#define MAX_THREADS 8
enum { M_SWEEP, M_OPT, M_EMB1, M_EMB8, N_METHODS };
static const char *const method_names[N_METHODS] = {"ours_sweep", "ours_optimized", "embree_1",
                                                    "embree_8"};

typedef struct opts {
    const char *path;
    uint32_t width, height, runs;
    uint32_t threads[MAX_THREADS], n_threads;
    double optimize_seconds;
    int embree_high;
    int no_embree;       /* --no-embree: ours only (development) */
    uint32_t node_width; /* --node-width 2|4 */
    bvh_builder start;   /* --start: the tree the optimizer starts from (default sweep) */
} opts;

/* --cpu-clock: time by process CPU time (clock()), for A/B runs on a busy machine with
 * one thread; wall-clock time otherwise. */
static int g_cpu_clock;

static double now(void) {
    if (g_cpu_clock) {
        return (double)clock() / CLOCKS_PER_SEC;
    }
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int parse_args(int argc, char **argv, opts *o) {
    memset(o, 0, sizeof *o);
    o->width = 1024;
    o->height = 768;
    o->runs = 5;
    o->threads[0] = 1;
    o->threads[1] = 2;
    o->n_threads = 2;
    o->optimize_seconds = 60.0;
    o->node_width = 4;
    o->start = BVH_BUILDER_SWEEP;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (a[0] != '-') {
            o->path = a;
            continue;
        }
        if (strcmp(a, "--no-embree") == 0) {
            o->no_embree = 1;
            continue;
        }
        if (strcmp(a, "--cpu-clock") == 0) {
            g_cpu_clock = 1;
            continue;
        }
        if (!v) {
            fprintf(stderr, "raycast_bench: %s needs a value\n", a);
            return -1;
        }
        ++i;
        if (strcmp(a, "--width") == 0) {
            o->width = (uint32_t)strtoul(v, NULL, 10);
        } else if (strcmp(a, "--height") == 0) {
            o->height = (uint32_t)strtoul(v, NULL, 10);
        } else if (strcmp(a, "--node-width") == 0) {
            o->node_width = (uint32_t)strtoul(v, NULL, 10);
        } else if (strcmp(a, "--runs") == 0) {
            o->runs = (uint32_t)strtoul(v, NULL, 10);
        } else if (strcmp(a, "--optimize-seconds") == 0) {
            o->optimize_seconds = strtod(v, NULL);
        } else if (strcmp(a, "--start") == 0) {
            if (!bvh_builder_parse(v, &o->start)) {
                fprintf(stderr, "raycast_bench: --start must be median, sweep or binned\n");
                return -1;
            }
        } else if (strcmp(a, "--embree-quality") == 0) {
            o->embree_high = strcmp(v, "high") == 0;
        } else if (strcmp(a, "--threads") == 0) {
            o->n_threads = 0;
            for (char *p = (char *)v; *p && o->n_threads < MAX_THREADS;) {
                o->threads[o->n_threads++] = (uint32_t)strtoul(p, &p, 10);
                p += *p == ',';
            }
        } else {
            fprintf(stderr, "raycast_bench: unknown option %s\n", a);
            return -1;
        }
    }
    if (!o->path || o->width % 8 || o->height % 8 || o->width == 0 || o->height == 0 ||
        o->runs == 0 || o->runs > MAX_RUNS || o->n_threads == 0) {
        fprintf(stderr, "usage: raycast_bench MESH [--width W] [--height H] (multiples of 8) "
                        "[--threads 1,2] [--runs 1..15] [--optimize-seconds S] "
                        "[--embree-quality medium|high] [--start median|sweep|binned]\n");
        return -1;
    }
    for (uint32_t i = 0; i < o->n_threads; ++i) {
        if (o->threads[i] == 0 || o->threads[i] > 64) {
            fprintf(stderr, "raycast_bench: thread counts must be 1..64\n");
            return -1;
        }
    }
    return 0;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, uint32_t n) {
    qsort(v, n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

typedef struct trees {
    bvh_tree *sweep, *opt;
    ray_bvh *rb[2];
    double build_s, optimize_s, cost_sweep, cost_opt;
} trees;

static int make_trees(const mesh *m, bvh_builder start, double opt_seconds, uint32_t width,
                      trees *t) {
    bo_error err;
    bo_error_clear(&err);
    bvh_build_config bc;
    bvh_build_config_defaults(&bc);
    bc.builder = start;
    double t0 = now();
    if (bvh_build_mesh(m, &bc, &t->sweep, &err) != BO_OK) {
        goto fail;
    }
    t->build_s = now() - t0;
    if (bvh_clone(t->sweep, &t->opt, &err) != BO_OK) {
        goto fail;
    }
    bvh_collapse_config cc;
    bvh_collapse_config_defaults(&cc);
    bvh_optimize_config oc;
    bvh_optimize_config_defaults(&oc);
    oc.track_collapsed = &cc;
    oc.time_limit = opt_seconds;
    t0 = now();
    if (opt_seconds > 0.0 && bvh_optimize(t->opt, &oc, NULL, NULL, &err) != BO_OK) {
        goto fail;
    }
    t->optimize_s = now() - t0;
    if (bvh_collapse(t->sweep, &cc, &err) != BO_OK || bvh_collapse(t->opt, &cc, &err) != BO_OK) {
        goto fail;
    }
    t->cost_sweep = bvh_cost_sah(t->sweep, &cc.cost);
    t->cost_opt = bvh_cost_sah(t->opt, &cc.cost);
    ray_bvh_config rc;
    ray_bvh_config_defaults(&rc);
    rc.width = width;
    if (ray_bvh_create(t->sweep, m, &rc, &t->rb[0], &err) != BO_OK ||
        ray_bvh_create(t->opt, m, &rc, &t->rb[1], &err) != BO_OK) {
        goto fail;
    }
    return 0;
fail:
    fprintf(stderr, "raycast_bench: %s\n", err.message);
    return -1;
}

/* One timed trace of method `mth`; returns seconds. */
static double trace(int mth, const trees *t, bench_embree *e, const ray *rays, size_t n, int shadow,
                    uint32_t n_threads, ray_hit *hits, uint8_t *occ) {
    ray_batch_config cfg;
    ray_batch_config_defaults(&cfg);
    cfg.n_threads = n_threads;
    double t0 = now();
    if (mth == M_SWEEP || mth == M_OPT) {
        const ray_bvh *rb = t->rb[mth == M_OPT];
        bo_status st = shadow ? ray_bvh_occluded_batch(rb, rays, n, &cfg, occ, NULL, NULL, NULL)
                              : ray_bvh_intersect_batch(rb, rays, n, &cfg, hits, NULL, NULL, NULL);
        if (st != BO_OK) {
            fprintf(stderr, "raycast_bench: batch failed (%s)\n", bo_status_name(st));
        }
    } else if (shadow) {
        bench_embree_occluded(e, rays, n, mth == M_EMB8 ? 8 : 1, n_threads, occ);
    } else {
        bench_embree_intersect(e, rays, n, mth == M_EMB8 ? 8 : 1, n_threads, hits);
    }
    return now() - t0;
}

typedef struct agreement {
    size_t hit_mismatch[N_METHODS]; /* against ours_sweep: hit/miss differs */
    size_t prim_mismatch[N_METHODS];
    size_t t_mismatch[N_METHODS]; /* both hit the same triangle, |dt| > 1e-4 t */
    size_t occ_mismatch[N_METHODS];
    size_t bitwise_diff_opt; /* ours: sweep and optimized hit records differ */
} agreement;

static void compare(const ray_hit *ref, const ray_hit *h, size_t n, const uint8_t *oref,
                    const uint8_t *o, size_t ns, int mth, agreement *a) {
    for (size_t i = 0; i < n; ++i) {
        bool hr = ref[i].prim_idx != RAY_NO_HIT, hh = h[i].prim_idx != RAY_NO_HIT;
        if (hr != hh) {
            a->hit_mismatch[mth]++;
        } else if (hr && ref[i].prim_idx != h[i].prim_idx) {
            a->prim_mismatch[mth]++;
        } else if (hr && fabs((double)ref[i].t - (double)h[i].t) > 1e-4 * (double)ref[i].t) {
            a->t_mismatch[mth]++;
        }
        if (mth == M_OPT && memcmp(&ref[i], &h[i], sizeof ref[i]) != 0) {
            a->bitwise_diff_opt++;
        }
    }
    for (size_t i = 0; i < ns; ++i) {
        a->occ_mismatch[mth] += oref[i] != o[i];
    }
}

static void print_json(const opts *o, const mesh *m, const trees *t, size_t n_primary,
                       size_t n_shadow, size_t n_hits, double mrays[][MAX_THREADS][2],
                       const agreement *a, const ray_counters cnt[2][2]) {
    ray_bvh_info info[2];
    ray_bvh_get_info(t->rb[0], &info[0]);
    ray_bvh_get_info(t->rb[1], &info[1]);
    printf("{\"mesh\": \"%s\", \"triangles\": %u, \"width\": %u, \"height\": %u, "
           "\"runs\": %u,\n",
           o->path, mesh_n_triangles(m), o->width, o->height, o->runs);
    printf(" \"node_width\": %u, \"start\": \"%s\",\n", info[0].width,
           bvh_builder_name(o->start));
    printf(" \"primary_rays\": %zu, \"primary_hits\": %zu, \"shadow_rays\": %zu,\n", n_primary,
           n_hits, n_shadow);
    printf(" \"build_seconds\": %.4f, \"optimize_seconds\": %.3f, \"sah_sweep\": %.4f, "
           "\"sah_optimized\": %.4f, \"embree_quality\": \"%s\",\n",
           t->build_s, t->optimize_s, t->cost_sweep, t->cost_opt,
           o->embree_high ? "high" : "medium");
    for (int k = 0; k < 2; ++k) {
        printf(" \"tree_%s\": {\"nodes\": %u, \"leaves\": %u, \"depth\": %u, \"bytes\": %zu, "
               "\"primary_node_visits\": %.2f, \"primary_tri_tests\": %.2f, "
               "\"shadow_node_visits\": %.2f, \"shadow_tri_tests\": %.2f},\n",
               k ? "optimized" : "sweep", info[k].n_nodes, info[k].n_leaves, info[k].depth,
               info[k].bytes, (double)cnt[k][0].node_visits / (double)n_primary,
               (double)cnt[k][0].tri_tests / (double)n_primary,
               (double)cnt[k][1].node_visits / (double)(n_shadow ? n_shadow : 1),
               (double)cnt[k][1].tri_tests / (double)(n_shadow ? n_shadow : 1));
    }
    printf(" \"mrays\": {");
    for (int mth = 0; mth < N_METHODS; ++mth) {
        printf("%s\"%s\": {", mth ? ", " : "", method_names[mth]);
        for (uint32_t ti = 0; ti < o->n_threads; ++ti) {
            printf("%s\"%u\": {\"primary\": %.3f, \"shadow\": %.3f}", ti ? ", " : "",
                   o->threads[ti], mrays[mth][ti][0], mrays[mth][ti][1]);
        }
        printf("}");
    }
    printf("},\n \"agreement\": {\"ours_sweep_vs_optimized_bitwise_diffs\": %zu",
           a->bitwise_diff_opt);
    for (int mth = 1; mth < N_METHODS; ++mth) {
        printf(", \"%s\": {\"hit_mismatch\": %zu, \"prim_mismatch\": %zu, \"t_mismatch\": %zu, "
               "\"occluded_mismatch\": %zu}",
               method_names[mth], a->hit_mismatch[mth], a->prim_mismatch[mth], a->t_mismatch[mth],
               a->occ_mismatch[mth]);
    }
    printf("}}\n");
}

int main(int argc, char **argv) {
    opts o;
    if (parse_args(argc, argv, &o) != 0) {
        return 2;
    }
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    if (scene_mesh_import_file(o.path, NULL, &m, &err) != BO_OK) {
        fprintf(stderr, "raycast_bench: %s\n", err.message);
        return 1;
    }
    trees t;
    memset(&t, 0, sizeof t);
    char msg[256];
    bench_embree *e = NULL;
    int rc = 1;
    size_t n = (size_t)o.width * o.height;
    ray *primary = malloc(sizeof *primary * n), *shadow = malloc(sizeof *shadow * n);
    ray_hit *ref = malloc(sizeof *ref * n), *hits = malloc(sizeof *hits * n);
    uint8_t *oref = malloc(n), *occ = malloc(n);
    if (!primary || !shadow || !ref || !hits || !oref || !occ) {
        fprintf(stderr, "raycast_bench: out of memory\n");
        goto done;
    }
    fprintf(stderr, "%s: %u triangles; building trees (optimizing up to %.0f s)\n", o.path,
            mesh_n_triangles(m), o.optimize_seconds);
    if (make_trees(m, o.start, o.optimize_seconds, o.node_width, &t) != 0) {
        goto done;
    }
    e = o.no_embree ? NULL : bench_embree_create(m, o.embree_high, msg, sizeof msg);
    if (!e && !o.no_embree) {
        fprintf(stderr, "raycast_bench: embree: %s\n", msg);
        goto done;
    }
    aabb bounds = mesh_bounds(m);
    float light[3];
    bench_light(&bounds, light);
    bench_primary_rays(&bounds, o.width, o.height, primary);
    /* The reference hits (ours, sweep tree) define the shadow rays every method traces. */
    ray_counters cnt[2][2];
    memset(cnt, 0, sizeof cnt);
    ray_batch_config one;
    ray_batch_config_defaults(&one);
    ray_bvh_intersect_batch(t.rb[0], primary, n, &one, ref, NULL, &cnt[0][0], NULL);
    size_t n_hits = 0;
    for (size_t i = 0; i < n; ++i) {
        n_hits += ref[i].prim_idx != RAY_NO_HIT;
    }
    size_t ns = bench_shadow_rays(primary, ref, n, light, shadow);
    ray_bvh_occluded_batch(t.rb[0], shadow, ns, &one, oref, NULL, &cnt[0][1], NULL);
    ray_bvh_intersect_batch(t.rb[1], primary, n, &one, hits, NULL, &cnt[1][0], NULL);
    ray_bvh_occluded_batch(t.rb[1], shadow, ns, &one, occ, NULL, &cnt[1][1], NULL);

    static double secs[N_METHODS][MAX_THREADS][2][MAX_RUNS];
    double mrays[N_METHODS][MAX_THREADS][2];
    agreement a;
    memset(&a, 0, sizeof a);
    for (uint32_t run = 0; run < o.runs; ++run) {
        fprintf(stderr, "  run %u/%u\n", run + 1, o.runs);
        for (uint32_t ti = 0; ti < o.n_threads; ++ti) {
            for (int mth = 0; mth < (o.no_embree ? M_EMB1 : N_METHODS); ++mth) {
                secs[mth][ti][0][run] = trace(mth, &t, e, primary, n, 0, o.threads[ti], hits, occ);
                secs[mth][ti][1][run] = trace(mth, &t, e, shadow, ns, 1, o.threads[ti], hits, occ);
                if (run == 0 && ti == 0 && mth != M_SWEEP) {
                    /* hits holds this method's primary hits only if the shadow trace did
                     * not overwrite them: it writes occ, so compare now. */
                    compare(ref, hits, n, oref, occ, ns, mth, &a);
                }
            }
        }
    }
    memset(mrays, 0, sizeof mrays);
    for (int mth = 0; mth < (o.no_embree ? M_EMB1 : N_METHODS); ++mth) {
        for (uint32_t ti = 0; ti < o.n_threads; ++ti) {
            mrays[mth][ti][0] = (double)n / median(secs[mth][ti][0], o.runs) * 1e-6;
            mrays[mth][ti][1] = (double)ns / median(secs[mth][ti][1], o.runs) * 1e-6;
            fprintf(stderr, "  %-15s %u thr: primary %7.2f  shadow %7.2f Mrays/s\n",
                    method_names[mth], o.threads[ti], mrays[mth][ti][0], mrays[mth][ti][1]);
        }
    }
    print_json(&o, m, &t, n, ns, n_hits, mrays, &a, (const ray_counters(*)[2])cnt);
    rc = 0;
done:
    bench_embree_destroy(e);
    ray_bvh_destroy(t.rb[0]);
    ray_bvh_destroy(t.rb[1]);
    bvh_destroy(t.sweep);
    bvh_destroy(t.opt);
    free(primary);
    free(shadow);
    free(ref);
    free(hits);
    free(oref);
    free(occ);
    mesh_destroy(m);
    return rc;
}
