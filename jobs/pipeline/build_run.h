/* The build pipeline shared by `bvhopt build` and `bvhopt main`: import a scene, build a
 * BVH (optionally several times, for timing), validate it, optionally SAH-collapse its
 * leaves, and measure it. Each stage is its own call so that callers can run them as
 * steps and insert more (optimize, render) between them. Private to the jobs module. */
#ifndef JOBS_BUILD_RUN_H
#define JOBS_BUILD_RUN_H

#include "core/build.h"
#include "core/bvh.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "core/mesh.h"
#include "core/status.h"
#include "scene_load.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define JOB_BUILD_MAX_REPEAT 10000u

typedef struct job__build_spec {
    const char *path;       /* the scene file (borrowed): a mesh file or a .pov scene */
    job__library_paths lib; /* -L: #include folders of a .pov scene */
    bvh_build_config build; /* builder and bins */
    bvh_cost_params cost;   /* C_T, C_I: for the collapse and for the reported cost */
    bool collapse;          /* SAH-collapse the leaves after building */
    uint32_t max_leaf_size; /* collapse cap; 1 when not collapsing */
    uint32_t repeat;        /* number of fresh builds; the median time is reported */
} job__build_spec;

typedef struct job__build_result {
    mesh *mesh;     /* owned */
    bvh_tree *tree; /* owned; the last build, collapsed if asked */
    uint32_t n_degenerate;
    bvh_stats stats;
    double sah_cost;
    double import_seconds;
    double build_seconds;      /* median of build_seconds_all */
    double *build_seconds_all; /* owned, n_builds entries, in build order */
    uint32_t n_builds;
    double validate_seconds; /* all bvh_validate_mesh calls together */
    double load_seconds;     /* reading a stored tree instead of building (0 when built):
                                the decoder's own validation included */
    double collapse_seconds; /* 0 without collapse */
} job__build_result;

/* Sweep SAH, default bins and costs, no collapse (max_leaf_size 1), repeat 1, no path. */
void job__build_spec_defaults(job__build_spec *spec);

/* Zeroes a result so that job__build_result_release is safe on it. */
void job__build_result_init(job__build_result *res);
/* Frees what res owns and zeroes it. NULL-safe. */
void job__build_result_release(job__build_result *res);

/* Stage 1: reads spec->path into res->mesh (job__scene_load_mesh: a .pov scene is
 * parsed with spec->lib and flattened to world space, any other file imported as a
 * mesh) and counts its degenerate triangles. */
bo_status job__build_import(const job__build_spec *spec, job__build_result *res, bo_error *err);

/* Stage 2: builds spec->repeat fresh trees over res->mesh, timing bvh_build_mesh alone
 * (CLOCK_MONOTONIC), keeps the last one and checks it with bvh_validate_mesh. A failed
 * validation is BO_ERR_INTERNAL. */
bo_status job__build_tree(const job__build_spec *spec, job__build_result *res, bo_error *err);

/* bvh_validate_mesh(res->tree, res->mesh), timed into res->validate_seconds; a failure
 * is a bug, hence BO_ERR_INTERNAL "the tree after <after> fails bvh_validate: ...". */
bo_status job__build_validate(job__build_result *res, const char *after, bo_error *err);

/* The median of values[0, n) (n >= 1), sorted in scratch (n entries). */
double job__build_median(const double *values, uint32_t n, double *scratch);

/* Seconds on CLOCK_MONOTONIC, for the stage timings. */
double job__build_now_seconds(void);

/* Stage 3: when spec->collapse, SAH-collapses res->tree (cap spec->max_leaf_size, costs
 * spec->cost) and validates it again; otherwise does nothing. */
bo_status job__build_collapse(const job__build_spec *spec, job__build_result *res, bo_error *err);
/* The same collapse on another tree (a kept copy), untimed and not validated. */
bo_status job__build_collapse_tree(const job__build_spec *spec, bvh_tree *tree, bo_error *err);

/* Stage 4: fills res->stats and res->sah_cost (with spec->cost). */
void job__build_measure(const job__build_spec *spec, job__build_result *res);

/* "1 triangle each" or "SAH collapse, max 8": the leaf policy, for reports. */
const char *job__build_leaf_policy_text(const job__build_spec *spec, char *buf, size_t size);

#endif
