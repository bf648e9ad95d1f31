/* raycast_bench: Mrays/s of bvhopt's raycaster (the start tree, by default sweep SAH, and
 * the optimized tree, at every node width asked for and accepted by ray_bvh_create) and
 * of Embree 3 (build quality medium and high, each with rtcIntersect1/rtcOccluded1 and
 * with the 8-wide packet calls under a coherent intersect context) on the same rays, in
 * the same run, on 1 and 2 threads; node visits and triangle tests per ray of ours; hit
 * agreement. Prints one JSON object on stdout.
 *
 *   raycast_bench MESH [--width 1024] [--height 768] [--threads 1,2] [--runs 5]
 *                      [--optimize-seconds 60] [--embree-quality medium|high|both]
 *                      [--embree-context coherent|incoherent] [--embree-group 8x1|4x2|both]
 *                      [--widths 4,8] [--node-width W] [--no-embree] [--cpu-clock]
 *                      [--start median|sweep|binned] [--isa auto|sse2|avx2|avx512]
 *                      [--objective sah|sah-ep|rays] [--sample-stride 8]
 * The packet calls take 8 consecutive rays, one row of an 8x8 tile (8x1), or a 4x2 pixel
 * block of the tile (4x2; shadow rays keep the primary rays' order, so there the block
 * holds the shadow rays of 8 neighbouring hits only while every primary ray hits); both
 * adds the 4x2 methods ("embree_Q_8_4x2") next to the 8x1 ones.
 * A width that ray_bvh_create rejects with BO_ERR_INVALID_ARG (e.g. 8 before the 8-wide
 * layout exists) is skipped with a message on stderr and listed in "widths_skipped".
 * The JSON keys say "sweep" for the start tree whatever --start is; "start" names it.
 * --objective picks what the optimizer minimises (bench_judge.h: sah, the default, as
 * before; sah-ep; rays). Whatever the objective, a ray sample of every --sample-stride-th
 * pixel of the bench's own rays prices every checkpoint of the run and both trees; the
 * JSON reports it (objective, sample, start_tree, optimized_tree, tree_used, checkpoints,
 * trace) and what the sample chose, "tree_used". The measured methods keep tracing the
 * start and the optimized tree. */
#include "raycast_bench.h"

#include "bench_embree.h"
#include "bench_judge.h"
#include "bench_rays.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "core/optimize.h"
#include "core/raycast.h"
#include "core/raycast_packet.h"
#include "scenes/mesh_import.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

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

/* "4,8" into v (at most cap entries); returns the count, 0 on a bad list. */
static uint32_t parse_list(const char *s, uint32_t *v, uint32_t cap) {
    uint32_t n = 0;
    for (char *p = (char *)s; *p;) {
        char *q;
        unsigned long x = strtoul(p, &q, 10);
        if (q == p || n == cap || x == 0 || x > 64) {
            return 0;
        }
        v[n++] = (uint32_t)x;
        p = q + (*q == ',');
        if (*q && *q != ',') {
            return 0;
        }
    }
    return n;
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
    o->widths[0] = 4;
    o->n_widths = 1;
    o->embree_medium = o->embree_high = 1;
    o->embree_coherent = BENCH_EMBREE_COHERENT;
    o->embree_groups = 1;
    o->start = BVH_BUILDER_SWEEP;
    o->objective = BENCH_OBJECTIVE_SAH;
    o->sample_stride = 8;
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
        } else if (strcmp(a, "--node-width") == 0 || strcmp(a, "--widths") == 0) {
            o->n_widths = parse_list(v, o->widths, MAX_WIDTHS);
            if (o->n_widths == 0) {
                fprintf(stderr, "raycast_bench: %s takes up to %d node widths, e.g. 4,8\n", a,
                        MAX_WIDTHS);
                return -1;
            }
        } else if (strcmp(a, "--runs") == 0) {
            o->runs = (uint32_t)strtoul(v, NULL, 10);
        } else if (strcmp(a, "--optimize-seconds") == 0) {
            o->optimize_seconds = strtod(v, NULL);
        } else if (strcmp(a, "--start") == 0) {
            if (!bvh_builder_parse(v, &o->start)) {
                fprintf(stderr, "raycast_bench: --start must be median, sweep or binned\n");
                return -1;
            }
        } else if (strcmp(a, "--objective") == 0) {
            if (!bench_objective_parse(v, &o->objective)) {
                fprintf(stderr, "raycast_bench: --objective must be sah, sah-ep or rays\n");
                return -1;
            }
        } else if (strcmp(a, "--sample-stride") == 0) {
            o->sample_stride = (uint32_t)strtoul(v, NULL, 10);
            if (o->sample_stride == 0) {
                fprintf(stderr, "raycast_bench: --sample-stride must be at least 1\n");
                return -1;
            }
        } else if (strcmp(a, "--embree-quality") == 0) {
            int both = strcmp(v, "both") == 0;
            o->embree_medium = both || strcmp(v, "medium") == 0;
            o->embree_high = both || strcmp(v, "high") == 0;
            if (!o->embree_medium && !o->embree_high) {
                fprintf(stderr, "raycast_bench: --embree-quality must be medium, high or both\n");
                return -1;
            }
        } else if (strcmp(a, "--isa") == 0) {
            static const struct {
                const char *name;
                ray_isa isa;
            } isas[] = {{"auto", RAY_ISA_AUTO},
                        {"sse2", RAY_ISA_SSE2},
                        {"avx2", RAY_ISA_AVX2},
                        {"avx512", RAY_ISA_AVX512}};
            size_t k = 0;
            while (k < 4 && strcmp(v, isas[k].name) != 0) {
                ++k;
            }
            if (k == 4) {
                fprintf(stderr, "raycast_bench: --isa must be auto, sse2, avx2 or avx512\n");
                return -1;
            }
            o->isa = isas[k].isa;
        } else if (strcmp(a, "--embree-context") == 0) {
            if (strcmp(v, "coherent") == 0) {
                o->embree_coherent = BENCH_EMBREE_COHERENT;
            } else if (strcmp(v, "incoherent") == 0) {
                o->embree_coherent = 0;
            } else {
                fprintf(stderr, "raycast_bench: --embree-context must be coherent or incoherent\n");
                return -1;
            }
        } else if (strcmp(a, "--embree-group") == 0) {
            if (strcmp(v, "8x1") == 0) {
                o->embree_groups = 1;
            } else if (strcmp(v, "4x2") == 0) {
                o->embree_groups = 2;
            } else if (strcmp(v, "both") == 0) {
                o->embree_groups = 3;
            } else {
                fprintf(stderr, "raycast_bench: --embree-group must be 8x1, 4x2 or both\n");
                return -1;
            }
        } else if (strcmp(a, "--threads") == 0) {
            o->n_threads = parse_list(v, o->threads, MAX_THREADS);
        } else {
            fprintf(stderr, "raycast_bench: unknown option %s\n", a);
            return -1;
        }
    }
    if (!o->path || o->width % 8 || o->height % 8 || o->width == 0 || o->height == 0 ||
        o->runs == 0 || o->runs > MAX_RUNS || o->n_threads == 0) {
        fprintf(stderr, "usage: raycast_bench MESH [--width W] [--height H] (multiples of 8) "
                        "[--threads 1,2] [--runs 1..15] [--optimize-seconds S] [--widths 4,8] "
                        "[--embree-quality medium|high|both] [--embree-context "
                        "coherent|incoherent] [--embree-group 8x1|4x2|both] [--no-embree] "
                        "[--start median|sweep|binned] [--objective sah|sah-ep|rays] "
                        "[--sample-stride N]\n");
        return -1;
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

static int make_trees(const mesh *m, const opts *o, trees *t) {
    bo_error err;
    bo_error_clear(&err);
    bvh_build_config bc;
    bvh_build_config_defaults(&bc);
    bc.builder = o->start;
    double t0 = now();
    if (bvh_build_mesh(m, &bc, &t->sweep, &err) != BO_OK) {
        goto fail;
    }
    t->build_s = now() - t0;
    if (bvh_clone(t->sweep, &t->opt, &err) != BO_OK) {
        goto fail;
    }
    bvh_collapse_config *cc = &t->cc;
    bvh_collapse_config_defaults(cc);
    uint32_t sample_threads = 1;
    for (uint32_t i = 0; i < o->n_threads; ++i) {
        sample_threads = o->threads[i] > sample_threads ? o->threads[i] : sample_threads;
    }
    if (bench_judge_create(m, t->sweep, o->objective, o->width, o->height, o->sample_stride,
                           sample_threads, cc, &t->judge, &err) != BO_OK ||
        bvh_trace_create(&t->trace, &err) != BO_OK) {
        goto fail;
    }
    bvh_optimize_config oc;
    bvh_optimize_config_defaults(&oc);
    oc.track_collapsed = cc;
    oc.time_limit = o->optimize_seconds;
    bench_judge_attach(t->judge, &oc);
    t0 = now();
    if (o->optimize_seconds > 0.0) {
        if (bvh_optimize(t->opt, &oc, &t->ores, t->trace, &err) != BO_OK) {
            goto fail;
        }
        const bo_error *ck_err;
        if (bench_judge_checkpoint_status(t->judge, &ck_err) != BO_OK) {
            fprintf(stderr, "raycast_bench: checkpoint: %s\n", ck_err->message);
            return -1;
        }
        t->rep.res = &t->ores;
        t->rep.trace = t->trace;
    }
    t->optimize_s = now() - t0;
    /* rays: the optimized tree is the cheapest checkpoint, already collapsed. */
    bvh_tree *kept = bench_judge_take_best(t->judge, &t->rep.kept_batch);
    t->rep.have_kept = kept != NULL;
    if (kept) {
        bvh_destroy(t->opt);
        t->opt = kept;
    }
    if (bvh_collapse(t->sweep, cc, &err) != BO_OK ||
        (!kept && bvh_collapse(t->opt, cc, &err) != BO_OK)) {
        goto fail;
    }
    t->cost_sweep = bvh_cost_sah(t->sweep, &cc->cost);
    t->cost_opt = bvh_cost_sah(t->opt, &cc->cost);
    t->rep.sah_start = t->cost_sweep;
    t->rep.sah_opt = t->cost_opt;
    if (bench_judge_price(t->judge, t->sweep, &t->rep.start, &err) != BO_OK ||
        bench_judge_price(t->judge, t->opt, &t->rep.opt, &err) != BO_OK) {
        goto fail;
    }
    for (uint32_t w = 0; w < o->n_widths; ++w) {
        ray_bvh_config rc;
        ray_bvh_config_defaults(&rc);
        rc.width = o->widths[w];
        rc.isa = o->isa;
        uint32_t k = t->n_widths;
        bo_status st = ray_bvh_create(t->sweep, m, &rc, &t->rb[k][0], &err);
        if (st == BO_OK) {
            st = ray_bvh_create(t->opt, m, &rc, &t->rb[k][1], &err);
            if (st != BO_OK) {
                ray_bvh_destroy(t->rb[k][0]);
                t->rb[k][0] = NULL;
            }
        }
        if (st == BO_ERR_INVALID_ARG) {
            /* A width this build's raycaster does not offer (yet): skip it. */
            fprintf(stderr, "raycast_bench: node width %u skipped: ray_bvh_create: %s\n",
                    o->widths[w], err.message);
            t->skipped[t->n_skipped] = o->widths[w];
            snprintf(t->skip_msg[t->n_skipped], sizeof t->skip_msg[0], "%s", err.message);
            ++t->n_skipped;
            bo_error_clear(&err);
            continue;
        }
        if (st != BO_OK) {
            goto fail;
        }
        t->widths[t->n_widths++] = o->widths[w];
    }
    if (t->n_widths == 0) {
        fprintf(stderr, "raycast_bench: no node width of --widths is supported\n");
        return -1;
    }
    return 0;
fail:
    fprintf(stderr, "raycast_bench: %s\n", err.message);
    return -1;
}

static uint32_t make_methods(const opts *o, const trees *t, method *ms) {
    uint32_t n = 0;
    for (uint32_t w = 0; w < t->n_widths; ++w) {
        for (uint32_t k = 0; k < 2; ++k) {
            method *m = &ms[n++];
            memset(m, 0, sizeof *m);
            snprintf(m->name, sizeof m->name, "ours_%s_w%u", k ? "optimized" : "sweep",
                     t->widths[w]);
            m->w = w;
            m->tree = k;
            if (t->widths[w] == 2) {
                continue; /* no packet kernel: the same single rays */
            }
            method *p = &ms[n++];
            *p = *m;
            snprintf(p->name, sizeof p->name, "ours_%s_w%u_pkt", k ? "optimized" : "sweep",
                     t->widths[w]);
            p->pkt = 1;
        }
    }
    for (int high = 0; high < 2 && !o->no_embree; ++high) {
        if (!(high ? o->embree_high : o->embree_medium)) {
            continue;
        }
        for (int g = 0; g < 3; ++g) { /* single rays, packets 8x1, packets 4x2 */
            if (g > 0 && !(o->embree_groups & g)) {
                continue;
            }
            method *m = &ms[n++];
            memset(m, 0, sizeof *m);
            snprintf(m->name, sizeof m->name, "embree_%s_%d%s", high ? "high" : "medium",
                     g ? 8 : 1, g == 2 && o->embree_groups == 3 ? "_4x2" : "");
            m->embree = 1;
            m->high = high;
            m->packet = g ? 8 : 1;
            m->flags = g ? o->embree_coherent | (g == 2 ? BENCH_EMBREE_BLOCK4X2 : 0) : 0;
        }
    }
    return n;
}

/* One timed trace of method m; returns seconds. */
static double trace(const method *m, const trees *t, bench_embree *const e[2],
                    const ray *rays, size_t n, int shadow, uint32_t n_threads, ray_hit *hits,
                    uint8_t *occ) {
    ray_batch_config cfg;
    ray_batch_config_defaults(&cfg);
    cfg.n_threads = n_threads;
    double t0 = now();
    if (!m->embree) {
        const ray_bvh *rb = t->rb[m->w][m->tree];
        bo_status st;
        if (m->pkt) {
            st = shadow ? ray_bvh_occluded_batch_packets(rb, rays, n, &cfg, occ, NULL, NULL)
                        : ray_bvh_intersect_batch_packets(rb, rays, n, &cfg, hits, NULL, NULL);
        } else {
            st = shadow ? ray_bvh_occluded_batch(rb, rays, n, &cfg, occ, NULL, NULL, NULL)
                        : ray_bvh_intersect_batch(rb, rays, n, &cfg, hits, NULL, NULL, NULL);
        }
        if (st != BO_OK) {
            fprintf(stderr, "raycast_bench: batch failed (%s)\n", bo_status_name(st));
        }
    } else if (shadow) {
        bench_embree_occluded(e[m->high], rays, n, m->packet, m->flags, n_threads, occ);
    } else {
        bench_embree_intersect(e[m->high], rays, n, m->packet, m->flags, n_threads, hits);
    }
    return now() - t0;
}

static void compare(const ray_hit *ref, const ray_hit *h, size_t n, const uint8_t *oref,
                    const uint8_t *o, size_t ns, agreement *a) {
    for (size_t i = 0; i < n; ++i) {
        bool hr = ref[i].prim_idx != RAY_NO_HIT, hh = h[i].prim_idx != RAY_NO_HIT;
        if (hr != hh) {
            a->hit_mismatch++;
        } else if (hr && ref[i].prim_idx != h[i].prim_idx) {
            a->prim_mismatch++;
        } else if (hr && fabs((double)ref[i].t - (double)h[i].t) > 1e-4 * (double)ref[i].t) {
            a->t_mismatch++;
        }
        if (memcmp(&ref[i], &h[i], sizeof ref[i]) != 0) {
            a->bitwise_diff++;
        }
    }
    for (size_t i = 0; i < ns; ++i) {
        a->occ_mismatch += oref[i] != o[i];
    }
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
    static trees t;
    static results res;
    static method ms[MAX_METHODS];
    char msg[256];
    bench_embree *e[2] = {NULL, NULL};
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
    if (make_trees(m, &o, &t) != 0) {
        goto done;
    }
    for (int high = 0; high < 2 && !o.no_embree; ++high) {
        if (!(high ? o.embree_high : o.embree_medium)) {
            continue;
        }
        e[high] = bench_embree_create(m, high, msg, sizeof msg);
        if (!e[high]) {
            fprintf(stderr, "raycast_bench: embree: %s\n", msg);
            goto done;
        }
        res.embree_build_s[high] = bench_embree_build_seconds(e[high]);
    }
    uint32_t n_methods = make_methods(&o, &t, ms);
    aabb bounds = mesh_bounds(m);
    float light[3];
    bench_light(&bounds, light);
    bench_primary_rays(&bounds, o.width, o.height, primary);
    /* The reference hits (ours, sweep tree, first width) define the shadow rays every
     * method traces; one single-threaded pass per tree and width counts the work. */
    ray_batch_config one;
    ray_batch_config_defaults(&one);
    ray_bvh_intersect_batch(t.rb[0][0], primary, n, &one, ref, NULL, &res.cnt[0][0][0], NULL);
    res.n_primary = n;
    for (size_t i = 0; i < n; ++i) {
        res.n_hits += ref[i].prim_idx != RAY_NO_HIT;
    }
    size_t ns = bench_shadow_rays(primary, ref, n, light, shadow);
    res.n_shadow = ns;
    ray_bvh_occluded_batch(t.rb[0][0], shadow, ns, &one, oref, NULL, &res.cnt[0][0][1], NULL);
    bench_judge_count_ref(t.judge, primary, ref, light, &t.rep.ref_hits, &t.rep.ref_shadow);
    for (uint32_t w = 0; w < t.n_widths; ++w) {
        for (uint32_t k = w ? 0 : 1; k < 2; ++k) {
            ray_bvh_intersect_batch(t.rb[w][k], primary, n, &one, hits, NULL, &res.cnt[w][k][0],
                                    NULL);
            ray_bvh_occluded_batch(t.rb[w][k], shadow, ns, &one, occ, NULL, &res.cnt[w][k][1],
                                   NULL);
        }
    }

    static double secs[MAX_METHODS][MAX_THREADS][2][MAX_RUNS];
    for (uint32_t run = 0; run < o.runs; ++run) {
        fprintf(stderr, "  run %u/%u\n", run + 1, o.runs);
        for (uint32_t ti = 0; ti < o.n_threads; ++ti) {
            for (uint32_t i = 0; i < n_methods; ++i) {
                secs[i][ti][0][run] =
                    trace(&ms[i], &t, e, primary, n, 0, o.threads[ti], hits, occ);
                secs[i][ti][1][run] =
                    trace(&ms[i], &t, e, shadow, ns, 1, o.threads[ti], hits, occ);
                if (run == 0 && ti == 0 && i > 0) {
                    /* hits holds this method's primary hits (the shadow trace writes
                     * occ), so compare now. */
                    compare(ref, hits, n, oref, occ, ns, &res.agree[i]);
                }
            }
        }
    }
    memcpy(res.run_s, secs, sizeof secs);
    for (uint32_t i = 0; i < n_methods; ++i) {
        for (uint32_t ti = 0; ti < o.n_threads; ++ti) {
            res.mrays[i][ti][0] = (double)n / median(secs[i][ti][0], o.runs) * 1e-6;
            res.mrays[i][ti][1] = (double)ns / median(secs[i][ti][1], o.runs) * 1e-6;
            fprintf(stderr, "  %-20s %u thr: primary %7.2f  shadow %7.2f Mrays/s\n", ms[i].name,
                    o.threads[ti], res.mrays[i][ti][0], res.mrays[i][ti][1]);
        }
    }
    raycast_bench_print_json(&o, m, &t, ms, n_methods, &res);
    rc = 0;
done:
    bench_embree_destroy(e[0]);
    bench_embree_destroy(e[1]);
    for (uint32_t w = 0; w < MAX_WIDTHS; ++w) {
        ray_bvh_destroy(t.rb[w][0]);
        ray_bvh_destroy(t.rb[w][1]);
    }
    bvh_destroy(t.sweep);
    bvh_destroy(t.opt);
    bench_judge_destroy(t.judge);
    bvh_trace_destroy(t.trace);
    free(primary);
    free(shadow);
    free(ref);
    free(hits);
    free(oref);
    free(occ);
    mesh_destroy(m);
    return rc;
}
