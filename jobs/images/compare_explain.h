/* The explaining verdict (issue-level rule, docs/povray-rules.md section 11): every pixel
 * that differs from POV-Ray's by more than the warn level is put in one class:
 * - artefact: traced again as POV-Ray does, it matches the reference within the warn
 *   level: first its block with POV-Ray's own triangle test (render_image_pixels with
 *   RENDER_INTERSECT_POVRAY; skipped when the render used that test), then, for what is
 *   left, the whole image in POV-Ray's one-thread order with the shadow cache kept
 *   across blocks (render_config.povray_cache_order). A precision artefact of POV-Ray's
 *   numerics, or of its cache;
 * - tie: its camera ray meets two or more triangles at the same depth (within 1e-5 of
 *   it, in POV-Ray's test): coplanar faces, where POV-Ray's own tree picks one;
 * - unexplained: the rest.
 * The explained verdict applies the section 9 metric to the unexplained pixels: nfail
 * and nwarn count them only, and the mean counts an artefact at its POV-Ray-mode error
 * and a tie as 0. The 20 worst pixels (raw error) are inspected (render_inspect_pixel)
 * for the report. Private to the jobs module. */
#ifndef JOBS_COMPARE_EXPLAIN_H
#define JOBS_COMPARE_EXPLAIN_H

#include "compare.h"
#include "core/bvh.h"
#include "core/mesh.h"
#include "core/render.h"
#include "core/scene.h"

#include <jansson.h>

#define JOB_EXPLAIN_WORST      20u   /* pixels inspected for the report */
#define JOB_EXPLAIN_LISTED     100u  /* positions listed per class */

typedef enum job__pixel_class {
    JOB_PIXEL_OK,       /* within the warn level */
    JOB_PIXEL_ARTEFACT, /* matches when traced with POV-Ray's test */
    JOB_PIXEL_TIE,      /* coplanar hits at the same depth */
    JOB_PIXEL_UNEXPLAINED,
    JOB_PIXEL_CLASSES
} job__pixel_class;

/* What a render was made of, to trace its pixels again. */
typedef struct job__render_input {
    const scene *s;
    const mesh *world;
    const bvh_tree *tree;
    const render_config *rc;
} job__render_input;

typedef struct job__explain_pixel {
    uint32_t x, y;
    double error;          /* largest channel difference, raw */
    job__pixel_class cls;
    float ours[3], ref[3]; /* ours rounded to half, as compared */
    bool retraced;
    float povray_mode[3];  /* when retraced: the POV-Ray-test value, rounded to half */
    render_pixel_probe probe;
} job__explain_pixel;

typedef struct job__explain {
    bool retraced;           /* the flagged pixels were traced with POV-Ray's test */
    bool retraced_in_order;  /* and then the whole image in POV-Ray's one-thread order */
    uint64_t flagged;        /* pixels above the warn level */
    uint64_t count[JOB_PIXEL_CLASSES];
    uint64_t tie_checked;    /* pixels checked for a tie (those not matched by re-tracing) */
    uint64_t nfail, nwarn;   /* unexplained pixels above the fail and warn levels */
    double mean_error;       /* the mean with explained pixels as described above */
    bool pass;               /* the explained verdict */
    double seconds;          /* re-tracing, tie checks and inspection */
    uint32_t width, height;
    uint8_t *cls;            /* width x height classes */
    uint32_t n_worst;
    job__explain_pixel worst[JOB_EXPLAIN_WORST];
    bool image_written[JOB_PIXEL_CLASSES]; /* class images (job__explain_write_images) */
} job__explain;

/* Classifies the pixels of `img` (rendered from `in`, 3 floats a pixel) against `ref`
 * (ref_channels a pixel), given their comparison `cmp` and its diff image (|ours - ref|
 * per channel, 3 floats a pixel). Fills *ex (release it with job__explain_release, also
 * on failure). */
bo_status job__explain_compare(const job__render_input *in, const float *img, const float *ref,
                               uint32_t ref_channels, const float *diff,
                               const job__compare_result *cmp, job__explain *ex /* out */,
                               bo_error *err);
void job__explain_release(job__explain *ex);

/* The file name of a class's image ("class_artefact.png", ...). */
const char *job__explain_image_name(job__pixel_class cls);

/* For each class with pixels: writes dir/<image name> (via a temporary and a rename): the
 * reference dimmed to a quarter, the class's pixels in red. */
bo_status job__explain_write_images(job__explain *ex, const float *ref, uint32_t ref_channels,
                                    const char *dir, bo_error *err);

/* The report's "explained" object: counts, positions, image names (NULL dir: names only),
 * the explained metric and verdict, and the worst pixels. NULL when out of memory. */
json_t *job__explain_json(const job__explain *ex);

/* One pixel's record as JSON (render_inspect_pixel), also for `bvhopt render --inspect`. */
json_t *job__pixel_probe_json(const render_pixel_probe *p);

#endif
