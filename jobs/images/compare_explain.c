/* The explaining verdict: classes of the differing pixels (compare_explain.h). */
#include "compare_explain.h"

#include "file_atomic.h"
#include "jobs/img.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now_seconds(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double pixel_error(const float *diff, size_t p) {
    float e = diff[3 * p];
    e = diff[3 * p + 1] > e ? diff[3 * p + 1] : e;
    return (double)(diff[3 * p + 2] > e ? diff[3 * p + 2] : e);
}

/* The largest channel difference and the channel mean of one re-traced pixel. */
static void retraced_error(const float *pov, const float *ref, uint32_t ref_ch, size_t p,
                           double *max, double *mean) {
    *max = 0.0;
    *mean = 0.0;
    for (int c = 0; c < 3; ++c) {
        double e = fabs((double)job__round_to_half(pov[3 * p + (size_t)c]) -
                        (double)ref[p * ref_ch + (size_t)c]);
        e = isnan(e) ? (double)INFINITY : e;
        *max = e > *max ? e : *max;
        *mean += e / 3.0;
    }
}

static bo_status scene_for(const job__render_input *in, render_intersect mode,
                           render_scene **rs, bo_error *err) {
    render_config rc = *in->rc;
    rc.intersect = mode;
    return render_scene_create(in->s, in->world, in->tree, &rc, rs, NULL, err);
}

/* The flagged pixels' indices, and the raw worst ones (up to JOB_EXPLAIN_WORST, error > 0,
 * largest first). */
static uint32_t *flag_pixels(const float *diff, size_t n_px, uint64_t *n_flagged,
                             uint32_t *worst, uint32_t *n_worst) {
    uint32_t *list = malloc((n_px > 0 ? n_px : 1) * sizeof *list);
    if (list == NULL) {
        return NULL;
    }
    *n_flagged = 0;
    *n_worst = 0;
    for (size_t p = 0; p < n_px; ++p) {
        double e = pixel_error(diff, p);
        if (e > JOB_COMPARE_WARN) {
            list[(*n_flagged)++] = (uint32_t)p;
        }
        if (!(e > 0.0)) {
            continue;
        }
        uint32_t k = *n_worst < JOB_EXPLAIN_WORST ? (*n_worst)++ : JOB_EXPLAIN_WORST;
        /* Insertion into the sorted short list; k == WORST: drop the smallest if lower. */
        if (k == JOB_EXPLAIN_WORST) {
            if (e <= pixel_error(diff, worst[k - 1])) {
                continue;
            }
            k--;
        }
        while (k > 0 && pixel_error(diff, worst[k - 1]) < e) {
            worst[k] = worst[k - 1];
            k--;
        }
        worst[k] = (uint32_t)p;
    }
    return list;
}

/* The explained metric over all pixels (compare_explain.h). */
static void explained_metric(job__explain *ex, const float *diff, const float *pov,
                             const float *ref, uint32_t ref_ch, const job__compare_result *cmp) {
    size_t n_px = (size_t)ex->width * ex->height;
    double sum = 0.0;
    for (size_t p = 0; p < n_px; ++p) {
        double e = pixel_error(diff, p);
        switch (ex->cls[p]) {
        case JOB_PIXEL_ARTEFACT: {
            double mx, mean;
            retraced_error(pov, ref, ref_ch, p, &mx, &mean);
            sum += 3.0 * mean;
            break;
        }
        case JOB_PIXEL_TIE:
            break;
        default:
            sum += (double)diff[3 * p] + (double)diff[3 * p + 1] + (double)diff[3 * p + 2];
            ex->nfail += ex->cls[p] == JOB_PIXEL_UNEXPLAINED && e > JOB_COMPARE_FAIL;
            ex->nwarn += ex->cls[p] == JOB_PIXEL_UNEXPLAINED;
            break;
        }
    }
    ex->mean_error = n_px > 0 ? sum / (3.0 * (double)n_px) : 0.0;
    ex->pass = ex->nfail <= cmp->allowed_fail && ex->nwarn <= cmp->allowed_warn &&
               ex->mean_error <= 1e-4;
}

static void fill_worst(job__explain *ex, const uint32_t *worst, const float *img, const float *ref,
                       uint32_t ref_ch, const float *diff, const float *pov) {
    for (uint32_t k = 0; k < ex->n_worst; ++k) {
        job__explain_pixel *w = &ex->worst[k];
        size_t p = worst[k];
        w->x = (uint32_t)(p % ex->width);
        w->y = (uint32_t)(p / ex->width);
        w->error = pixel_error(diff, p);
        w->cls = (job__pixel_class)ex->cls[p];
        w->retraced = ex->retraced && w->cls != JOB_PIXEL_OK;
        for (int c = 0; c < 3; ++c) {
            w->ours[c] = job__round_to_half(img[3 * p + (size_t)c]);
            w->ref[c] = ref[p * ref_ch + (size_t)c];
            w->povray_mode[c] = w->retraced ? job__round_to_half(pov[3 * p + (size_t)c]) : 0.0f;
        }
    }
}

/* Flagged pixels not yet explained that match the reference within the warn level as
 * re-traced in pov become artefacts. */
static void classify_retraced(job__explain *ex, const uint32_t *flagged, const float *pov,
                              const float *ref, uint32_t ref_ch) {
    for (uint64_t i = 0; i < ex->flagged; ++i) {
        size_t p = flagged[i];
        double mx, mean;
        retraced_error(pov, ref, ref_ch, p, &mx, &mean);
        if (ex->cls[p] != JOB_PIXEL_ARTEFACT && mx <= JOB_COMPARE_WARN) {
            ex->cls[p] = JOB_PIXEL_ARTEFACT;
            ex->count[JOB_PIXEL_ARTEFACT]++;
        }
    }
}

/* The POV-Ray-order render (render_config.povray_cache_order) into pov, for the flagged
 * pixels not explained yet. */
static bo_status retrace_in_order(job__explain *ex, const render_scene *rs, const render_config *rc,
                                  const uint32_t *flagged, float *pov, bo_error *err) {
    size_t n_px = (size_t)ex->width * ex->height;
    float *seq = malloc(n_px * 3 * sizeof *seq);
    if (seq == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory to trace again");
    }
    render_config one = *rc;
    one.povray_cache_order = true;
    bo_status st = render_image(rs, &one, seq, NULL, err);
    for (uint64_t i = 0; i < ex->flagged && st == BO_OK; ++i) {
        size_t p = flagged[i];
        if (ex->cls[p] != JOB_PIXEL_ARTEFACT) {
            memcpy(pov + 3 * p, seq + 3 * p, 3 * sizeof *pov);
        }
    }
    free(seq);
    ex->retraced = ex->retraced || st == BO_OK;
    ex->retraced_in_order = st == BO_OK;
    return st;
}

bo_status job__explain_compare(const job__render_input *in, const float *img, const float *ref,
                               uint32_t ref_channels, const float *diff,
                               const job__compare_result *cmp, job__explain *ex,
                               bo_error *err) {
    double t0 = now_seconds();
    memset(ex, 0, sizeof *ex);
    ex->width = cmp->width;
    ex->height = cmp->height;
    size_t n_px = (size_t)ex->width * ex->height;
    uint32_t worst[JOB_EXPLAIN_WORST];
    ex->cls = calloc(n_px > 0 ? n_px : 1, 1);
    uint32_t *flagged = flag_pixels(diff, n_px, &ex->flagged, worst, &ex->n_worst);
    float *pov = NULL;
    render_scene *pov_rs = NULL, *own_rs = NULL;
    bo_status st = BO_OK;
    if (ex->cls == NULL || flagged == NULL) {
        st = bo_error_set(err, BO_ERR_NOMEM, "out of memory to explain the comparison");
    }
    bool own_is_pov = in->rc->intersect == RENDER_INTERSECT_POVRAY;
    if (st == BO_OK && ex->flagged > 0) {
        st = scene_for(in, RENDER_INTERSECT_POVRAY, &pov_rs, err);
    }
    if (st == BO_OK && ex->flagged > 0) {
        pov = malloc(n_px * 3 * sizeof *pov);
        st = pov != NULL ? BO_OK
                         : bo_error_set(err, BO_ERR_NOMEM, "out of memory to trace again");
    }
    /* The render's own cancel stays: a job's cancel or wall limit stops the re-traces
     * as it stops the render. */
    render_config rc = *in->rc;
    rc.intersect = RENDER_INTERSECT_POVRAY;
    /* First the flagged pixels' blocks with POV-Ray's triangle test (a render in that
     * mode already is one). */
    if (st == BO_OK && ex->flagged > 0 && !own_is_pov) {
        st = render_image_pixels(pov_rs, &rc, flagged, (uint32_t)ex->flagged, pov, NULL, err);
        ex->retraced = st == BO_OK;
        if (st == BO_OK) {
            classify_retraced(ex, flagged, pov, ref, ref_channels);
        }
    }
    /* Then, for what is left, the whole image as POV-Ray's one thread renders it: blocks
     * in order, the shadow cache kept across them (a pixel at a block's top row can take
     * its blocker from the row above). */
    if (st == BO_OK && ex->flagged > ex->count[JOB_PIXEL_ARTEFACT]) {
        st = retrace_in_order(ex, pov_rs, &rc, flagged, pov, err);
        if (st == BO_OK) {
            classify_retraced(ex, flagged, pov, ref, ref_channels);
        }
    }
    for (uint64_t i = 0; i < ex->flagged && st == BO_OK; ++i) {
        size_t p = flagged[i];
        if (ex->cls[p] == JOB_PIXEL_ARTEFACT) {
            continue;
        }
        job__pixel_class c = JOB_PIXEL_UNEXPLAINED;
        uint32_t n_same = 0;
        ex->tie_checked++;
        st = render_pixel_ties(pov_rs, in->rc, (uint32_t)(p % ex->width),
                               (uint32_t)(p / ex->width), &n_same, err);
        if (st == BO_OK && n_same >= 2) {
            c = JOB_PIXEL_TIE;
        }
        ex->cls[p] = (uint8_t)c;
        ex->count[c]++;
    }
    if (st == BO_OK) {
        explained_metric(ex, diff, pov, ref, ref_channels, cmp);
        fill_worst(ex, worst, img, ref, ref_channels, diff, pov);
    }
    if (st == BO_OK && ex->n_worst > 0) {
        st = own_is_pov && pov_rs != NULL ? BO_OK : scene_for(in, in->rc->intersect, &own_rs, err);
    }
    const render_scene *own = own_rs != NULL ? own_rs : pov_rs;
    for (uint32_t k = 0; k < ex->n_worst && st == BO_OK; ++k) {
        st = render_inspect_pixel(own, in->rc, ex->worst[k].x, ex->worst[k].y, &ex->worst[k].probe,
                                  err);
    }
    render_scene_destroy(own_rs);
    render_scene_destroy(pov_rs);
    free(pov);
    free(flagged);
    ex->seconds = now_seconds() - t0;
    return st;
}

void job__explain_release(job__explain *ex) {
    if (ex == NULL) {
        return;
    }
    for (uint32_t k = 0; k < ex->n_worst; ++k) {
        render_pixel_probe_release(&ex->worst[k].probe);
    }
    free(ex->cls);
    ex->cls = NULL;
    ex->n_worst = 0;
}

static const char *const image_names[JOB_PIXEL_CLASSES] = {
    NULL, "class_artefact.png", "class_tie.png", "class_unexplained.png"};

const char *job__explain_image_name(job__pixel_class cls) {
    return cls < JOB_PIXEL_CLASSES ? image_names[cls] : NULL;
}

bo_status job__explain_write_images(job__explain *ex, const float *ref, uint32_t ref_channels,
                                    const char *dir, bo_error *err) {
    size_t n_px = (size_t)ex->width * ex->height;
    float *rgb = NULL;
    bo_status st = BO_OK;
    for (int c = JOB_PIXEL_ARTEFACT; c < JOB_PIXEL_CLASSES && st == BO_OK; ++c) {
        if (ex->count[c] == 0) {
            continue;
        }
        if (rgb == NULL && (rgb = malloc(n_px * 3 * sizeof *rgb)) == NULL) {
            return bo_error_set(err, BO_ERR_NOMEM, "out of memory for a class image");
        }
        for (size_t p = 0; p < n_px; ++p) {
            bool in = ex->cls[p] == c;
            for (int k = 0; k < 3; ++k) {
                float r = ref[p * ref_channels + (size_t)k];
                rgb[3 * p + (size_t)k] = in ? (k == 0 ? 1.0f : 0.1f) : 0.25f * r;
            }
        }
        char path[4200], tmp[4210];
        (void)snprintf(path, sizeof path, "%s/%s", dir, image_names[c]);
        (void)snprintf(tmp, sizeof tmp, "%s.tmp.png", path);
        st = img_write_png(tmp, rgb, ex->width, ex->height, err);
        st = st == BO_OK ? job__file_atomic_publish(tmp, path, err) : st;
        if (st != BO_OK) {
            (void)remove(tmp);
        }
        ex->image_written[c] = st == BO_OK;
    }
    free(rgb);
    return st;
}
