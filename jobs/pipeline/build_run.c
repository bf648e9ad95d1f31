/* The build pipeline: import, timed builds, validation, leaf collapse, measurement. */
#include "build_run.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

double job__build_now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

void job__build_spec_defaults(job__build_spec *spec) {
    memset(spec, 0, sizeof *spec);
    bvh_build_config_defaults(&spec->build);
    bvh_cost_params_defaults(&spec->cost);
    spec->collapse = false;
    spec->max_leaf_size = 1;
    spec->repeat = 1;
}

void job__build_result_init(job__build_result *res) {
    memset(res, 0, sizeof *res);
}

void job__build_result_release(job__build_result *res) {
    if (!res) {
        return;
    }
    bvh_destroy(res->tree);
    mesh_destroy(res->mesh);
    free(res->build_seconds_all);
    job__build_result_init(res);
}

bo_status job__build_import(const job__build_spec *spec, job__build_result *res, bo_error *err) {
    double t0 = job__build_now_seconds();
    bo_status st = job__scene_load_mesh(spec->path, &spec->lib, &res->mesh, err);
    res->import_seconds = job__build_now_seconds() - t0;
    if (st == BO_OK) {
        res->n_degenerate = mesh_count_degenerate(res->mesh);
    }
    return st;
}

static int compare_doubles(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double job__build_median(const double *values, uint32_t n, double *scratch) {
    memcpy(scratch, values, sizeof(double) * n);
    qsort(scratch, n, sizeof(double), compare_doubles);
    return n % 2 ? scratch[n / 2] : 0.5 * (scratch[n / 2 - 1] + scratch[n / 2]);
}

bo_status job__build_validate(job__build_result *res, const char *after, bo_error *err) {
    double t0 = job__build_now_seconds();
    bo_error local;
    bo_error_clear(&local);
    bo_status st = bvh_validate_mesh(res->tree, res->mesh, &local);
    res->validate_seconds += job__build_now_seconds() - t0;
    if (st == BO_OK) {
        return BO_OK;
    }
    return bo_error_set(err, BO_ERR_INTERNAL, "the tree after %s fails bvh_validate: %s", after,
                        local.message);
}

bo_status job__build_tree(const job__build_spec *spec, job__build_result *res, bo_error *err) {
    if (mesh_n_triangles(res->mesh) == 0) {
        /* A scene of only dropped (degenerate) triangles, or of none: POV-Ray renders it
         * as background, but there is no tree to build, optimize or trace. */
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "%s: no triangles to build a BVH over (a degenerate triangle is "
                            "dropped, as POV-Ray drops it)",
                            spec->path);
    }
    uint32_t n = spec->repeat ? spec->repeat : 1;
    double *scratch = NULL;
    res->build_seconds_all = calloc(n, sizeof(double));
    scratch = calloc(n, sizeof(double));
    if (!res->build_seconds_all || !scratch) {
        free(scratch);
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate %u build timings", n);
    }
    bo_status st = BO_OK;
    for (uint32_t i = 0; i < n; ++i) {
        bvh_destroy(res->tree); /* each build starts from scratch */
        res->tree = NULL;
        double t0 = job__build_now_seconds();
        st = bvh_build_mesh(res->mesh, &spec->build, &res->tree, err);
        res->build_seconds_all[i] = job__build_now_seconds() - t0;
        if (st != BO_OK) {
            bo_error_prefix(err, "%s: %s build: ", spec->path,
                            bvh_builder_name(spec->build.builder));
            goto done;
        }
        res->n_builds = i + 1;
    }
    res->build_seconds = job__build_median(res->build_seconds_all, n, scratch);
    if (!spec->collapse) { /* else the collapsed tree, the one traced, is checked */
        st = job__build_validate(res, "building", err);
    }
done:
    free(scratch);
    return st;
}

static void collapse_config(const job__build_spec *spec, bvh_collapse_config *cfg) {
    bvh_collapse_config_defaults(cfg);
    cfg->max_leaf_size = spec->max_leaf_size;
    cfg->cost = spec->cost;
}

bo_status job__build_collapse(const job__build_spec *spec, job__build_result *res, bo_error *err) {
    res->collapse_seconds = 0.0;
    if (!spec->collapse) {
        return BO_OK;
    }
    bvh_collapse_config cfg;
    collapse_config(spec, &cfg);
    double t0 = job__build_now_seconds();
    bo_status st = bvh_collapse(res->tree, &cfg, err);
    res->collapse_seconds = job__build_now_seconds() - t0;
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: leaf collapse: ", spec->path);
        return st;
    }
    return job__build_validate(res, "building and the leaf collapse", err);
}

bo_status job__build_collapse_tree(const job__build_spec *spec, bvh_tree *tree, bo_error *err) {
    if (!spec->collapse) {
        return BO_OK;
    }
    bvh_collapse_config cfg;
    collapse_config(spec, &cfg);
    bo_status st = bvh_collapse(tree, &cfg, err);
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: leaf collapse: ", spec->path);
    }
    return st;
}

void job__build_measure(const job__build_spec *spec, job__build_result *res) {
    bvh_stats_compute(res->tree, &res->stats);
    res->sah_cost = bvh_cost_sah(res->tree, &spec->cost);
}

const char *job__build_leaf_policy_text(const job__build_spec *spec, char *buf, size_t size) {
    if (spec->collapse) {
        (void)snprintf(buf, size, "SAH collapse, max %u", spec->max_leaf_size);
    } else {
        (void)snprintf(buf, size, "1 triangle each");
    }
    return buf;
}
