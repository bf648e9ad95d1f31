/* The render stage shared by `bvhopt render` and the job pipeline: trace one tree into a
 * new image, compare an image with a reference file (section 9 metric, diff image), and
 * the JSON of both for reports. Private to the jobs module. */
#ifndef JOBS_RENDER_RUN_H
#define JOBS_RENDER_RUN_H

#include "compare.h"
#include "compare_explain.h"
#include "core/ray_sample.h"
#include "core/render.h"
#include "core/scene.h"

#include <jansson.h>

/* Optional pricing of the rendered tree on a ray sample (core/ray_sample.h), done on the
 * render's own flattened tree between the preparation and the render, so it costs no
 * second flattening and falls in neither timing. */
typedef struct job__render_price {
    const ray_sample *sample;
    const bvh_cost_params *cost;
    ray_sample_cost *out;
} job__render_price;

/* Renders `tree` over `world` (scene_flatten of s) into *img (malloc'd, width x height
 * x 3 floats; the caller frees it, also on failure). price NULL: no pricing. */
bo_status job__render_tree(const scene *s, const mesh *world, const bvh_tree *tree,
                           const render_config *rc, const job__render_price *price,
                           float **img /* out */, render_stats *stats /* out */, bo_error *err);

/* Reads ref_path, checks its size against in->rc's, compares img (rendered from in)
 * with it into *out and writes the difference image to diff_path (EXR, written in place:
 * callers that need an atomic file pass a temp name and publish it). With ex, the
 * differing pixels are explained too (compare_explain.h: release *ex after, also on
 * failure) and the class images go into class_dir. */
bo_status job__compare_reference_file(const job__render_input *in, const float *img,
                                      const char *ref_path, const char *diff_path,
                                      const char *class_dir, job__compare_result *out /* out */,
                                      job__explain *ex /* out */, bo_error *err);

/* Ray counts, per-ray node visits and triangle tests, seconds and Mrays/s. NULL when
 * out of memory. */
json_t *job__render_stats_json(const render_stats *s);

/* nfail, nwarn, their allowances, mean, RMS, PSNR (null when infinite), max and where,
 * raw_verdict (the section 9 metric) and verdict (the explained one when ex is given,
 * else the raw one) and ex's "explained" object; reference and diff name the files
 * (either may be NULL: left out). */
json_t *job__compare_json(const job__compare_result *c, const job__explain *ex,
                          const char *reference, const char *diff);

/* All rays of a render: primary, shadow and cached-object tests. */
uint64_t job__render_total_rays(const render_stats *s);

#endif
