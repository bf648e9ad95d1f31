/* The functions of the OpenImageIO module (img_oiio.cpp, built as the loadable module
 * libbvhopt_imageio.so). img.c loads it on the first image call, so that programs which
 * never read or write an image do not pay for OpenImageIO's ~260 shared libraries at
 * start-up (measured: 0.5 s for every bvhopt run with it linked, 21 ms without).
 * Same contracts as the img_* functions of jobs/img.h. Private to the jobs module. */
#ifndef JOBS_IMG_MODULE_H
#define JOBS_IMG_MODULE_H

#include "core/status.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define IMG_MODULE_FILE "libbvhopt_imageio.so"

typedef bo_status (*img_module_write_fn)(const char *path, const float *rgb, uint32_t width,
                                         uint32_t height, bo_error *err);
typedef bo_status (*img_module_read_fn)(const char *path, float **pixels, uint32_t *width,
                                        uint32_t *height, uint32_t *channels, bo_error *err);
typedef void (*img_module_free_fn)(float *pixels);

bo_status img_module_write_exr(const char *path, const float *rgb, uint32_t width,
                               uint32_t height, bo_error *err);
bo_status img_module_write_png(const char *path, const float *rgb, uint32_t width,
                               uint32_t height, bo_error *err);
bo_status img_module_read(const char *path, float **pixels, uint32_t *width, uint32_t *height,
                          uint32_t *channels, bo_error *err);
void img_module_free(float *pixels);
/* "OpenImageIO 2.4.7": the library the module was built with. */
const char *img_module_version(void);

#ifdef __cplusplus
}
#endif

#endif
