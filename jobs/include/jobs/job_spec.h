/* job_spec: what one job asks for, as the service stores it (JSON) and the pipeline runs
 * it (job_pipeline.h). One struct, three ways in: defaults, a JSON object (the body of
 * POST /v1/jobs and the stored spec), and key=value pairs (the query parameters of a
 * one-shot submission, and `bvhopt batch`). Every way validates each field and names the
 * bad one; to_json writes the canonical form (all fields, fixed order), so two specs
 * that mean the same have the same text and the same hash.
 *
 * JSON form (every member optional except scene):
 *   {"scene": "<64 hex scene id> | <bundled scene name>",
 *    "render": {"width": 640, "height": 480, "threads": 0, "intersect": "watertight"},
 *    "bvh": {"builder": "sweep", "bins": 32, "ct": 3, "ci": 2, "optimize": true,
 *            "select": "combined", "objective": "rays", "batch": 0.01, "converge": 20,
 *            "seed": 1,
 *            "collapse": true, "max_leaf": 8},
 *    "limits": {"time_limit": 10, "max_batches": 0, "target_cost": 0, "wall_seconds": 600},
 *    "reference": "povray" | "none",
 *    "priority": 50,
 *    "artifacts": {"bvh_bin": false}}
 * Query form: the same leaves by their own names (width, height, threads, intersect, builder, bins,
 * ct, ci, optimize, select, objective, batch, converge, seed, collapse, max_leaf, time_limit,
 * max_batches, target_cost, wall_seconds, reference, priority, bvh_bin, scene).
 * artifacts.bvh_bin asks for the traced tree as the artifact bvh.bin (core/bvh_file.h's
 * format, read back with jobs/bvh_io.h over the job's scene); off by default. */
#ifndef JOBS_JOB_SPEC_H
#define JOBS_JOB_SPEC_H

#include "core/build.h"
#include "core/cost.h"
#include "core/optimize.h"
#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define JOB_SPEC_SCENE_SIZE 80

/* What the optimizer aims at (jobs/pipeline/ray_judge.h prices the trees on a sample of the
 * job's own rays). SAH: the SAH's moves, the tree of lowest SAH cost kept. SAH_EP: the
 * SAH mixed with where the sampled rays end (core's BVH_OBJECTIVE_SAH_EP). RAYS: the
 * SAH's moves, and the tree kept is the optimizer checkpoint (the start included) whose
 * sampled ray cost is lowest. Whatever the objective, the job traces whichever of the
 * built and the optimized tree the sample prices lower. */
typedef enum job_objective {
    JOB_OBJECTIVE_SAH,
    JOB_OBJECTIVE_SAH_EP,
    JOB_OBJECTIVE_RAYS,
} job_objective;

/* "sah", "sah-ep", "rays"; parse returns false for another name. */
const char *job_objective_name(job_objective o);
bool job_objective_parse(const char *name, job_objective *out);

typedef struct job_spec {
    char scene[JOB_SPEC_SCENE_SIZE]; /* scene id (64 lowercase hex) or bundled name */
    /* bvh */
    bvh_builder builder; /* sweep */
    uint32_t bins;       /* binned builder, 2..256; 32 */
    bvh_cost_params cost;
    bool optimize; /* true */
    bvh_select_measure select;
    job_objective objective; /* rays */
    double batch_fraction;   /* (0, 1]; 0.01 */
    uint32_t converge;       /* batches without a new best; 20; 0 = off */
    uint64_t seed;           /* 1 */
    bool collapse;           /* true */
    uint32_t max_leaf;       /* 1..64; 8 */
    /* limits */
    double time_limit;    /* optimizer seconds; 10; 0 = none */
    uint32_t max_batches; /* 0 = none */
    double target_cost;   /* 0 = none; compared with the cost in the leaf policy */
    double wall_seconds;  /* the whole job; 600; 0 = none. Exceeding it fails the job */
    /* render */
    uint32_t width, height; /* 640 x 480, 1..16384 each */
    uint32_t threads;       /* 0 = all cores */
    bool intersect_povray;  /* false: the watertight triangle test; true: POV-Ray's own
                               (render_config.intersect) */
    bool reference_povray;  /* false */
    int priority;           /* 0..100; 50 */
    /* artifacts */
    bool artifact_bvh; /* bvh_bin; false. true: the traced tree is written as bvh.bin */
} job_spec;

/* The defaults above, scene "". */
void job_spec_defaults(job_spec *spec);

/* True for a bundled scene name: 1-63 characters of [a-z0-9_-], starting with a letter
 * or digit. (A scene id is 64 hex characters and also passes; callers tell them apart
 * by job_spec_scene_is_id.) */
bool job_spec_scene_name_is_valid(const char *name);
/* True when scene is exactly 64 lowercase hex characters. */
bool job_spec_scene_is_id(const char *scene);

/* Parses a JSON object over the defaults. Unknown members, wrong types and values out of
 * range are BO_ERR_INVALID_ARG naming the member ("bvh.builder: expected one of median,
 * sweep, binned, got 'x'"). A missing or malformed scene is BO_ERR_INVALID_ARG too. */
bo_status job_spec_from_json(const char *json, size_t len, job_spec *out /* out */, bo_error *err);

/* Sets one field from its query-parameter name and text value (see above). Unknown key
 * or bad value: BO_ERR_INVALID_ARG naming it. */
bo_status job_spec_set(job_spec *spec, const char *key, const char *value, bo_error *err);

/* The canonical JSON text (malloc'd, caller frees); NULL when out of memory. */
char *job_spec_to_json(const job_spec *spec);

/* What the spec asks for beyond the defaults: the canonical JSON of the scene and of the
 * fields whose value differs from job_spec_defaults' (malloc'd; NULL when out of memory).
 * The Idempotency-Key hash is taken over it, so that a field added in a later version,
 * left at its default, does not turn a retry of the same request into a conflict. */
char *job_spec_identity_json(const job_spec *spec);

#ifdef __cplusplus
}
#endif

#endif
