/* Browser-viewable copies of a comparison's images: reference.png (the POV-Ray reference,
 * encoded as preview.png is) and diff.png (a heat map of the per-pixel difference). A
 * browser cannot show EXR; the dashboard (/ui/) shows these. Private to the jobs module. */
#ifndef JOBS_COMPARE_PNG_H
#define JOBS_COMPARE_PNG_H

#include "core/status.h"

#include <stdint.h>

/* Below this error (JOB_COMPARE_WARN) a pixel of diff.png is black; from it to 1 the
 * colour climbs a log scale (3 decades), dark purple, red, orange, pale yellow. */
#define JOB_DIFF_HEAT_MIN 0.001

/* The heat map of a difference image: diff is width x height x 3 floats (|ours - ref|
 * per channel, as diff.exr holds); rgb (same size) receives linear values that
 * img_write_png encodes to the map's sRGB colours. A pixel's error is its largest
 * channel difference (as the comparison counts it); NaN counts as the largest error. */
void job__diff_heat(const float *diff, uint32_t width, uint32_t height, float *rgb /* out */);

/* Reads DIR/reference.exr and DIR/diff.exr and publishes DIR/reference.png and
 * DIR/diff.png (each written to a temp file, then renamed). DIR may be as long as a
 * job's out_dir (JOB_PIPELINE_PATH_SIZE); a longer one is BO_ERR_LIMIT, never a cut path. */
bo_status job__compare_write_pngs(const char *dir, bo_error *err);

#endif
