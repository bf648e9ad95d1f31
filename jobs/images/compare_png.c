/* reference.png and diff.png next to a comparison's EXR files (compare_png.h). */
#include "compare_png.h"

#include "file_atomic.h"
#include "jobs/img.h"
#include "jobs/job_pipeline.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HEAT_LEVELS 256

/* Room for DIR (a job's out_dir: up to JOB_PIPELINE_PATH_SIZE) and the longest name
 * joined here, "/reference.png.tmp.png" (22 bytes), as write_images sizes its own. */
#define PNG_PATH_SIZE (JOB_PIPELINE_PATH_SIZE + 32)

/* The map's colours in sRGB codes, at t = 0, 1/4, 1/2, 3/4, 1 (close to matplotlib's
 * "inferno", whose brightness rises steadily, so the order of errors reads in grey too). */
static const float heat_stops[5][3] = {
    {40, 11, 84}, {120, 28, 109}, {212, 72, 66}, {251, 155, 6}, {252, 255, 164}};

static float srgb_decode(float code) {
    float c = code / 255.0f;
    return c <= 0.04045f ? c / 12.92f : powf((c + 0.055f) / 1.055f, 2.4f);
}

/* Linear values of HEAT_LEVELS colours along the stops. */
static void heat_table(float table[HEAT_LEVELS][3]) {
    for (int i = 0; i < HEAT_LEVELS; ++i) {
        float t = 4.0f * (float)i / (float)(HEAT_LEVELS - 1);
        int s = t >= 4.0f ? 3 : (int)t;
        float f = t - (float)s;
        for (int k = 0; k < 3; ++k) {
            float code = heat_stops[s][k] + f * (heat_stops[s + 1][k] - heat_stops[s][k]);
            table[i][k] = srgb_decode(code);
        }
    }
}

void job__diff_heat(const float *diff, uint32_t width, uint32_t height, float *rgb) {
    float table[HEAT_LEVELS][3];
    heat_table(table);
    const double decades = -log10(JOB_DIFF_HEAT_MIN);
    size_t n = (size_t)width * height;
    for (size_t p = 0; p < n; ++p) {
        const float *d = &diff[3 * p];
        bool nan = isnan(d[0]) || isnan(d[1]) || isnan(d[2]);
        float e = fmaxf(fmaxf(fabsf(d[0]), fabsf(d[1])), fabsf(d[2]));
        float *out = &rgb[3 * p];
        if (!nan && (double)e < JOB_DIFF_HEAT_MIN) {
            out[0] = out[1] = out[2] = 0.0f;
            continue;
        }
        double t = nan ? 1.0 : log10((double)e / JOB_DIFF_HEAT_MIN) / decades;
        t = t > 1.0 ? 1.0 : t;
        int level = (int)lround(t * (HEAT_LEVELS - 1));
        memcpy(out, table[level], sizeof table[level]);
    }
}

/* dst = DIR/NAME SUFFIX; a path that does not fit is BO_ERR_LIMIT (never written to a
 * cut name, which add_artifact would not find). */
static bo_status join_path(char *dst, size_t size, const char *dir, const char *name,
                           const char *suffix, bo_error *err) {
    int n = snprintf(dst, size, "%s/%s%s", dir, name, suffix);
    if (n < 0 || (size_t)n >= size) {
        return bo_error_set(err, BO_ERR_LIMIT, "%s: the path of %s%s is longer than %zu bytes", dir,
                            name, suffix, size - 1);
    }
    return BO_OK;
}

/* Writes rgb (3 channels) as DIR/NAME through a temp file. */
static bo_status publish_png(const char *dir, const char *name, const float *rgb, uint32_t w,
                             uint32_t h, bo_error *err) {
    char path[PNG_PATH_SIZE], tmp[PNG_PATH_SIZE];
    bo_status st = join_path(path, sizeof path, dir, name, "", err);
    st = st == BO_OK ? join_path(tmp, sizeof tmp, dir, name, ".tmp.png", err) : st;
    if (st != BO_OK) {
        return st;
    }
    st = img_write_png(tmp, rgb, w, h, err);
    st = st == BO_OK ? job__file_atomic_publish(tmp, path, err) : st;
    if (st != BO_OK) {
        (void)remove(tmp);
    }
    return st;
}

/* Reads DIR/NAME as a w x h image of 3 channels or more (*px: img_free). */
static bo_status read_rgb(const char *dir, const char *name, float **px, uint32_t *w, uint32_t *h,
                          uint32_t *ch, bo_error *err) {
    char path[PNG_PATH_SIZE];
    bo_status st = join_path(path, sizeof path, dir, name, "", err);
    st = st == BO_OK ? img_read(path, px, w, h, ch, err) : st;
    if (st == BO_OK && *ch < 3) {
        img_free(*px);
        *px = NULL;
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "%s has %u channels; need RGB", path, *ch);
    }
    return st;
}

bo_status job__compare_write_pngs(const char *dir, bo_error *err) {
    float *ref = NULL, *diff = NULL, *rgb = NULL;
    uint32_t w = 0, h = 0, ch = 0, dw = 0, dh = 0, dch = 0;
    bo_status st = read_rgb(dir, "reference.exr", &ref, &w, &h, &ch, err);
    st = st == BO_OK ? read_rgb(dir, "diff.exr", &diff, &dw, &dh, &dch, err) : st;
    if (st == BO_OK && (dw != w || dh != h)) {
        st = bo_error_set(err, BO_ERR_INTERNAL, "%s: diff.exr is %u x %u, reference.exr %u x %u",
                          dir, dw, dh, w, h);
    }
    size_t n = (size_t)w * h;
    if (st == BO_OK && (rgb = malloc(n * 3 * sizeof *rgb)) == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "out of memory for a %u x %u PNG", w, h);
    }
    if (st == BO_OK) {
        for (size_t p = 0; p < n; ++p) {
            memcpy(&rgb[3 * p], &ref[p * ch], 3 * sizeof *rgb);
        }
        st = publish_png(dir, "reference.png", rgb, w, h, err);
    }
    if (st == BO_OK) {
        /* diff.exr may carry more than 3 channels; the heat map reads 3 per pixel. */
        for (size_t p = 0; p < n; ++p) {
            memmove(&diff[3 * p], &diff[p * dch], 3 * sizeof *diff);
        }
        job__diff_heat(diff, w, h, rgb);
        st = publish_png(dir, "diff.png", rgb, w, h, err);
    }
    free(rgb);
    img_free(diff);
    img_free(ref);
    return st;
}
