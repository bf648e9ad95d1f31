/* Image files through OpenImageIO, behind a plain C interface (the only C++ in the tree
 * is its implementation, jobs/images/img_oiio.cpp). Pixels are float, row-major, row 0 at
 * the top, `channels` interleaved per pixel. Every function catches every exception:
 * failures come back as BO_ERR_IO (or BO_ERR_NOMEM) with the path and OIIO's text. */
#ifndef JOBS_IMG_H
#define JOBS_IMG_H

#include "core/status.h"

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Writes width x height x 3 linear floats as an OpenEXR file: half RGB, ZIP compression,
 * as POV-Ray's +FE output. */
bo_status img_write_exr(const char *path, const float *rgb, uint32_t width, uint32_t height,
                        bo_error *err);

/* Writes width x height x 3 linear floats as an 8-bit sRGB-encoded PNG preview (values
 * clamped to [0, 1] before encoding). */
bo_status img_write_png(const char *path, const float *rgb, uint32_t width, uint32_t height,
                        bo_error *err);

/* Both of the above for one image, the PNG on a second thread while this one writes the
 * EXR (the two writes took about the same time, one after the other). The EXR's error
 * wins when both fail; without a thread, one after the other. */
bo_status img_write_exr_png(const char *exr_path, const char *png_path, const float *rgb,
                            uint32_t width, uint32_t height, bo_error *err);

/* Reads any image OIIO knows as floats (*pixels: malloc'd, width x height x channels,
 * released with img_free). On failure *pixels is NULL. */
bo_status img_read(const char *path, float **pixels /* out */, uint32_t *width /* out */,
                   uint32_t *height /* out */, uint32_t *channels /* out */, bo_error *err);

/* Frees a buffer from img_read. NULL-safe. */
void img_free(float *pixels);

/* "OpenImageIO 2.4.7", from the loaded module (loading it if needed), or a text saying
 * it is not loaded. Static text. */
const char *img_library_version(void);

/* Loading the module in the background: img_preload_async starts a thread that loads
 * it (what the first img_* call would otherwise do, ~0.5 s for OpenImageIO's ~260
 * shared libraries), so that a caller can parse, build and render meanwhile. Every
 * img_* call waits for a load in progress, so calls may come before the join; a failed
 * load is reported by them as without preloading. *out is the thread's handle (NULL on
 * failure: BO_ERR_NOMEM, or BO_ERR_EXTERNAL when no thread starts; the module then
 * loads on first use). */
typedef struct img_preload img_preload;
bo_status img_preload_async(img_preload **out /* out */, bo_error *err);

/* Waits for the loading thread to finish and frees the handle. NULL-safe. Call it
 * before exiting or forking. */
void img_preload_join(img_preload *p);

/* Whether the load has finished (true for NULL). While it runs, the dynamic loader's
 * lock stalls every pthread_create of the process (0.24 s for one, measured): work that
 * would start threads waits for the load or does without them. */
bool img_preload_done(img_preload *p);

#ifdef __cplusplus
}
#endif

#endif
