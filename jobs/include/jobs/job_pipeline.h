/* job_pipeline: one job from scene to report. Phases, in order:
 *   parsing     read the .pov (or frame a mesh file as a scene), flatten to world space
 *   building    the spec's builder, validated
 *   optimizing  bvh_optimize under the spec's limits; skipped when optimize is off or the
 *               built tree already meets target_cost
 *   collapsing  SAH leaf collapse (skipped when collapse is off)
 *   rendering   primary rays, and shadow rays only for lights that cast them
 *   encoding    image.exr and preview.png; bvh.bin (the traced tree) when artifact_bvh
 *   reference   POV-Ray renders reference.exr (skipped unless reference_povray)
 *   comparing   the section 9 metric, diff.exr, and reference.png and diff.png for
 *               browsers (skipped without a reference)
 *   reporting   report.json and convergence.json
 * Every artifact is written to a temporary name in out_dir, fsynced and renamed (a
 * reader never sees a torn file); the result lists the artifacts written, with sizes and
 * SHA-256. The report names every phase as "run" (with seconds) or "skipped" (with the
 * reason).
 *
 * Failures: the status says what kind, and result->fail_reason says why in the job
 * store's words: "parse_error" (the scene text: a syntax error, or an #include that is
 * missing or refused; err holds file:line:column), "limit" (a cap of input->limits, e.g.
 * triangles), "timeout" (wall_seconds passed), "canceled"
 * (hooks->cancel said so), "reference_failed" (POV-Ray failed), "internal". A FAIL
 * verdict of the comparison is not a failure: the job succeeds and the report says FAIL.
 *
 * Thread safety: one call per thread; calls on different threads share nothing but the
 * image module (loaded once) and mesh import (serialized inside). */
#ifndef JOBS_JOB_PIPELINE_H
#define JOBS_JOB_PIPELINE_H

#include "core/status.h"
#include "jobs/job_spec.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define JOB_PIPELINE_MAX_ARTIFACTS 16
#define JOB_PIPELINE_PATH_SIZE     4200

typedef struct job_pipeline_hooks {
    void *user;
    /* At the start of every phase (name as above) and during long ones; progress 0-1 of
     * the whole job. May be NULL. */
    void (*phase)(void *user, const char *phase, double progress);
    /* One convergence sample of the optimizer: after each batch (cost = the current SAH
     * cost with one triangle per leaf, best_cost the lowest so far). May be NULL. */
    void (*sample)(void *user, double seconds, uint32_t batch, double cost, double best_cost);
    /* Polled between phases and after every optimizer batch; true stops the job with
     * BO_ERR_CANCELLED. May be NULL. */
    bool (*cancel)(void *user);
} job_pipeline_hooks;

typedef struct job_pipeline_limits {
    uint32_t max_triangles; /* 0 = none */
    uint64_t max_pixels;    /* width * height; 0 = none */
} job_pipeline_limits;

typedef struct job_pipeline_input {
    const job_spec *spec;
    const char *scene_path;   /* a .pov file, or a mesh file (framed as `convert` does) */
    const char *const *include_dirs; /* extra #include folders (the scene's own folder is
                                        always searched first); may be NULL */
    size_t n_include_dirs;
    /* Includes only from the scene's own folder (no absolute names, "..", or symlinks
     * out; include_dirs unused): the service's rule for scenes it did not write. */
    bool confined;
    const char *out_dir;      /* exists; artifacts are written here */
    job_pipeline_limits limits;
    const char *povray;       /* the POV-Ray program; NULL = "povray" on PATH */
} job_pipeline_input;

typedef struct job_pipeline_artifact {
    char name[64]; /* "image.exr", "preview.png", "bvh.bin", "reference.exr",
                      "reference.png", "diff.exr", "diff.png", the class images,
                      "report.json", "convergence.json" */
    char path[JOB_PIPELINE_PATH_SIZE];
    int64_t bytes;
    char sha256[65];
} job_pipeline_artifact;

typedef struct job_pipeline_result {
    char *report_json;       /* the report (also written as report.json); NULL on failure
                                before the report */
    job_pipeline_artifact artifacts[JOB_PIPELINE_MAX_ARTIFACTS];
    size_t n_artifacts;
    const char *fail_reason; /* static text, NULL on success */
    bool compared;           /* a reference was compared */
    bool pass;               /* the comparison's verdict (false when not compared) */
    /* Headline numbers, for batches and summaries. */
    uint32_t triangles;
    double sah_cost_before, sah_cost_after; /* in the spec's leaf policy */
    double render_seconds;                  /* tracing the optimized tree */
    double mean_error;                      /* of the comparison; 0 when not compared */
    double total_seconds;
} job_pipeline_result;

/* Zeroes a result. */
void job_pipeline_result_init(job_pipeline_result *res);
/* Frees what res owns and zeroes it. NULL-safe. */
void job_pipeline_result_release(job_pipeline_result *res);

/* Runs the job. hooks may be NULL. On failure res->fail_reason is set and the artifacts
 * already written stay listed in res. */
bo_status job_pipeline_run(const job_pipeline_input *input, const job_pipeline_hooks *hooks,
                           job_pipeline_result *res /* out */, bo_error *err);

/* Parses the scene at scene_path as the parsing phase would, with its include rule
 * (confined as job_pipeline_input.confined), and discards it: for a service that refuses
 * a broken scene when it is submitted rather than when its job runs. A mesh file (any name
 * not ending in .pov) is BO_OK unread. A fault of the scene text (syntax, an #include that
 * is missing, refused or unreadable) is BO_ERR_PARSE with err's position set and the
 * message starting "file:line:column: "; other failures (memory, a scene file that cannot
 * be read) keep their status. */
bo_status job_pipeline_check_scene(const char *scene_path, bool confined, bo_error *err);

/* The share of a job's progress (0-1) at the start of the named phase, as the phase hook
 * passes it; -1 for a name that is not a phase. */
double job_pipeline_phase_progress(const char *phase);

/* "bvhopt 0.x", "OpenImageIO 2.4.x" (or "not loaded"), "POV-Ray 3.7.x" (or "not
 * found"): for reports and /readyz. Static text, computed once. */
const char *job_pipeline_version_bvhopt(void);

/* Loads what the first job would otherwise load (the image module, ~260 shared
 * libraries, half a second) so that a long-running service pays it at start-up, not in
 * its first job's timings. Returns the OpenImageIO version text. Thread-safe. */
const char *job_pipeline_warm_up(void);

#ifdef __cplusplus
}
#endif

#endif
