/* raycast_bench's JSON report (see raycast_bench.c for the keys' meaning). */
#include "raycast_bench.h"

#include <stdio.h>

static double per_ray(uint64_t v, size_t n) {
    return (double)v / (double)(n ? n : 1);
}

void raycast_bench_print_json(const opts *o, const mesh *m, const trees *t, const method *ms,
                              uint32_t n_methods, const results *r) {
    printf("{\"mesh\": \"%s\", \"triangles\": %u, \"width\": %u, \"height\": %u, "
           "\"runs\": %u,\n",
           o->path, mesh_n_triangles(m), o->width, o->height, o->runs);
    printf(" \"node_widths\": [");
    for (uint32_t w = 0; w < t->n_widths; ++w) {
        printf("%s%u", w ? ", " : "", t->widths[w]);
    }
    printf("], \"node_isas\": [");
    static const char *const isa_names[] = {"auto", "sse2", "avx2", "avx512"};
    for (uint32_t w = 0; w < t->n_widths; ++w) {
        ray_bvh_info info;
        ray_bvh_get_info(t->rb[w][0], &info);
        printf("%s\"%s\"", w ? ", " : "", isa_names[info.isa]);
    }
    printf("], \"widths_skipped\": [");
    for (uint32_t w = 0; w < t->n_skipped; ++w) {
        printf("%s{\"width\": %u, \"message\": \"", w ? ", " : "", t->skipped[w]);
        for (const char *c = t->skip_msg[w]; *c; ++c) {
            if (*c == '"' || *c == '\\') {
                putchar('\\');
            }
            putchar((unsigned char)*c >= 0x20 ? *c : ' ');
        }
        printf("\"}");
    }
    printf("], \"start\": \"%s\",\n", bvh_builder_name(o->start));
    printf(" \"primary_rays\": %zu, \"primary_hits\": %zu, \"shadow_rays\": %zu,\n", r->n_primary,
           r->n_hits, r->n_shadow);
    printf(" \"build_seconds\": %.4f, \"optimize_seconds\": %.3f, \"sah_sweep\": %.4f, "
           "\"sah_optimized\": %.4f,\n",
           t->build_s, t->optimize_s, t->cost_sweep, t->cost_opt);
    bench_judge_print_json(stdout, t->judge, &t->rep);
    printf(" \"embree\": {\"qualities\": [");
    int first = 1;
    for (int high = 0; high < 2 && !o->no_embree; ++high) {
        if (high ? o->embree_high : o->embree_medium) {
            printf("%s\"%s\"", first ? "" : ", ", high ? "high" : "medium");
            first = 0;
        }
    }
    printf("], \"build_seconds\": {\"medium\": %.4f, \"high\": %.4f}, \"packet_context\": "
           "\"%s\", \"packet_group\": \"%s\"},\n",
           r->embree_build_s[0], r->embree_build_s[1],
           o->embree_coherent ? "coherent" : "incoherent",
           o->embree_groups == 3   ? "both"
           : o->embree_groups == 2 ? "4x2"
                                   : "8x1");
    printf(" \"trees\": {");
    for (uint32_t w = 0; w < t->n_widths; ++w) {
        for (uint32_t k = 0; k < 2; ++k) {
            ray_bvh_info info;
            ray_bvh_get_info(t->rb[w][k], &info);
            const ray_counters *c = r->cnt[w][k];
            printf("%s\n  \"%s_w%u\": {\"width\": %u, \"nodes\": %u, \"leaves\": %u, "
                   "\"depth\": %u, \"bytes\": %zu, \"primary_node_visits\": %.2f, "
                   "\"primary_tri_tests\": %.2f, \"shadow_node_visits\": %.2f, "
                   "\"shadow_tri_tests\": %.2f}",
                   w || k ? "," : "", k ? "optimized" : "sweep", t->widths[w], info.width,
                   info.n_nodes, info.n_leaves, info.depth, info.bytes,
                   per_ray(c[0].node_visits, r->n_primary), per_ray(c[0].tri_tests, r->n_primary),
                   per_ray(c[1].node_visits, r->n_shadow), per_ray(c[1].tri_tests, r->n_shadow));
        }
    }
    printf("},\n \"methods\": [");
    for (uint32_t i = 0; i < n_methods; ++i) {
        printf("%s\"%s\"", i ? ", " : "", ms[i].name);
    }
    printf("],\n \"mrays\": {");
    for (uint32_t i = 0; i < n_methods; ++i) {
        printf("%s\n  \"%s\": {", i ? "," : "", ms[i].name);
        for (uint32_t ti = 0; ti < o->n_threads; ++ti) {
            printf("%s\"%u\": {\"primary\": %.3f, \"shadow\": %.3f}", ti ? ", " : "",
                   o->threads[ti], r->mrays[i][ti][0], r->mrays[i][ti][1]);
        }
        printf("}");
    }
    printf("},\n \"run_seconds\": {");
    for (uint32_t i = 0; i < n_methods; ++i) {
        printf("%s\n  \"%s\": {", i ? "," : "", ms[i].name);
        for (uint32_t ti = 0; ti < o->n_threads; ++ti) {
            printf("%s\"%u\": {", ti ? ", " : "", o->threads[ti]);
            for (int k = 0; k < 2; ++k) {
                printf("%s\"%s\": [", k ? ", " : "", k ? "shadow" : "primary");
                for (uint32_t run = 0; run < o->runs; ++run) {
                    printf("%s%.6g", run ? ", " : "", r->run_s[i][ti][k][run]);
                }
                printf("]");
            }
            printf("}");
        }
        printf("}");
    }
    printf("},\n \"agreement\": {\"reference\": \"%s\"", ms[0].name);
    for (uint32_t i = 1; i < n_methods; ++i) {
        const agreement *a = &r->agree[i];
        printf(",\n  \"%s\": {\"hit_mismatch\": %zu, \"prim_mismatch\": %zu, \"t_mismatch\": %zu, "
               "\"occluded_mismatch\": %zu, \"bitwise_diffs\": %zu}",
               ms[i].name, a->hit_mismatch, a->prim_mismatch, a->t_mismatch, a->occ_mismatch,
               a->bitwise_diff);
    }
    printf("}}\n");
}
