/* The render stage shared by `bvhopt render` and the job pipeline: trace one tree into a
 * new image, compare an image with a reference file (section 9 metric, diff image), and
 * the JSON of both for reports. Private to the jobs module. */
#ifndef JOBS_RENDER_RUN_H
#define JOBS_RENDER_RUN_H

#include "compare.h"
#include "core/render.h"
#include "core/scene.h"

#include <jansson.h>

/* Renders `tree` over `world` (scene_flatten of s) into *img (malloc'd, width x height
 * x 3 floats; the caller frees it, also on failure). */
bo_status job__render_tree(const scene *s, const mesh *world, const bvh_tree *tree,
                           const render_config *rc, float **img /* out */,
                           render_stats *stats /* out */, bo_error *err);

/* Reads ref_path, checks its size against width x height, compares img with it into
 * *out and writes the difference image to diff_path (EXR, written in place: callers
 * that need an atomic file pass a temp name and publish it). */
bo_status job__compare_reference_file(const float *img, uint32_t width, uint32_t height,
                                      const char *ref_path, const char *diff_path,
                                      job__compare_result *out /* out */, bo_error *err);

/* Ray counts, per-ray node visits and triangle tests, seconds and Mrays/s. NULL when
 * out of memory. */
json_t *job__render_stats_json(const render_stats *s);

/* nfail, nwarn, their allowances, mean, RMS, PSNR (null when infinite), max and where,
 * verdict; reference and diff name the files (either may be NULL: left out). */
json_t *job__compare_json(const job__compare_result *c, const char *reference, const char *diff);

/* All rays of a render: primary, shadow and cached-object tests. */
uint64_t job__render_total_rays(const render_stats *s);

#endif
