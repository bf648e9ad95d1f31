/* Rendering one tree, comparing with a reference file, and their report JSON. */
#include "render_run.h"

#include "jobs/img.h"
#include "json_put.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

bo_status job__render_tree(const scene *s, const mesh *world, const bvh_tree *tree,
                           const render_config *rc, const job__render_price *price, float **img,
                           render_stats *stats, bo_error *err) {
    size_t n = (size_t)rc->width * rc->height * 3;
    *img = malloc(n * sizeof **img);
    if (*img == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for a %u x %u image", rc->width,
                            rc->height);
    }
    /* Touched before the render, so that its first-touch page faults (about 2 us a
     * page: 5 ms for 1024 x 768) fall outside the render's time. */
    memset(*img, 0, n * sizeof **img);
    render_scene *rs = NULL;
    bo_status st = render_scene_create(s, world, tree, rc, &rs, stats, err);
    if (st == BO_OK && price != NULL) {
        st = ray_sample_cost_of_flat(price->sample, render_scene_ray_bvh(rs), price->cost,
                                     rc->n_threads, price->out, err);
    }
    if (st == BO_OK) {
        st = render_image(rs, rc, *img, stats, err);
    }
    render_scene_destroy(rs);
    return st;
}

bo_status job__compare_reference_file(const job__render_input *in, const float *img,
                                      const char *ref_path, const char *diff_path,
                                      const char *class_dir, job__compare_result *out,
                                      job__explain *ex, bo_error *err) {
    if (ex != NULL) {
        memset(ex, 0, sizeof *ex);
    }
    uint32_t width = in->rc->width, height = in->rc->height;
    float *px = NULL;
    uint32_t w = 0, h = 0, ch = 0;
    bo_status st = img_read(ref_path, &px, &w, &h, &ch, err);
    if (st != BO_OK) {
        return st;
    }
    if (w != width || h != height || ch < 3) {
        img_free(px);
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "reference %s is %u x %u with %u channels; need %u x %u RGB",
                            ref_path, w, h, ch, width, height);
    }
    float *diff = malloc((size_t)w * h * 3 * sizeof *diff);
    if (diff == NULL) {
        img_free(px);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the difference image");
    }
    job__compare_images(img, 3, px, ch, w, h, diff, out);
    st = img_write_exr(diff_path, diff, w, h, err);
    if (st == BO_OK && ex != NULL) {
        st = job__explain_compare(in, img, px, ch, diff, out, ex, err);
        st = st == BO_OK ? job__explain_write_images(ex, px, ch, class_dir, err) : st;
    }
    img_free(px);
    free(diff);
    return st;
}

uint64_t job__render_total_rays(const render_stats *s) {
    return s->primary_rays + s->shadow_rays + s->cache_tests;
}

static double per_ray(uint64_t n, uint64_t rays) {
    return rays > 0 ? (double)n / (double)rays : 0.0;
}

json_t *job__render_stats_json(const render_stats *s) {
    json_t *j = json_object();
    uint64_t all = job__render_total_rays(s);
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "primary_rays", json_integer((json_int_t)s->primary_rays));
    ok = ok && job__json_put(j, "primary_hits", json_integer((json_int_t)s->primary_hits));
    ok = ok && job__json_put(j, "shadow_rays", json_integer((json_int_t)s->shadow_rays));
    ok = ok && job__json_put(j, "shadow_blocked", json_integer((json_int_t)s->shadow_blocked));
    ok = ok && job__json_put(j, "cache_tests", json_integer((json_int_t)s->cache_tests));
    ok = ok && job__json_put(j, "cache_hits", json_integer((json_int_t)s->cache_hits));
    ok = ok && job__json_put(j, "total_rays", json_integer((json_int_t)all));
    ok = ok && job__json_put(j, "primary_node_visits_per_ray",
                             json_real(per_ray(s->primary.node_visits, s->primary_rays)));
    ok = ok && job__json_put(j, "primary_tri_tests_per_ray",
                             json_real(per_ray(s->primary.tri_tests, s->primary_rays)));
    uint64_t ns = s->shadow_rays + s->cache_tests;
    ok = ok && job__json_put(j, "shadow_node_visits_per_ray",
                             json_real(per_ray(s->shadow.node_visits, ns)));
    ok = ok &&
         job__json_put(j, "shadow_tri_tests_per_ray", json_real(per_ray(s->shadow.tri_tests, ns)));
    ok = ok && job__json_put(j, "prepare_seconds", json_real(s->prepare_seconds));
    ok = ok && job__json_put(j, "render_seconds", json_real(s->trace_seconds));
    ok = ok && job__json_put(
                   j, "mrays_per_second",
                   json_real(s->trace_seconds > 0 ? 1e-6 * (double)all / s->trace_seconds : 0.0));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

json_t *job__compare_json(const job__compare_result *c, const job__explain *ex,
                          const char *reference, const char *diff) {
    json_t *j = json_object();
    bool ok = j != NULL;
    if (reference != NULL) {
        ok = ok && job__json_put(j, "reference", json_string(reference));
    }
    if (diff != NULL) {
        ok = ok && job__json_put(j, "diff", json_string(diff));
    }
    ok = ok && job__json_put(j, "nfail", json_integer((json_int_t)c->nfail));
    ok = ok && job__json_put(j, "nwarn", json_integer((json_int_t)c->nwarn));
    ok = ok && job__json_put(j, "allowed_fail", json_integer((json_int_t)c->allowed_fail));
    ok = ok && job__json_put(j, "allowed_warn", json_integer((json_int_t)c->allowed_warn));
    ok = ok && job__json_put(j, "mean_error", json_real(c->mean_error));
    ok = ok && job__json_put(j, "rms_error", json_real(c->rms_error));
    ok = ok && job__json_put(j, "psnr", isinf(c->psnr) ? json_null() : json_real(c->psnr));
    ok = ok && job__json_put(j, "max_error", json_real(c->max_error));
    ok = ok && job__json_put(j, "max_x", json_integer(c->max_x));
    ok = ok && job__json_put(j, "max_y", json_integer(c->max_y));
    ok = ok && job__json_put(j, "max_c", json_integer(c->max_c));
    ok = ok && job__json_put(j, "raw_verdict", json_string(c->pass ? "PASS" : "FAIL"));
    bool pass = ex != NULL ? ex->pass : c->pass;
    ok = ok && job__json_put(j, "verdict", json_string(pass ? "PASS" : "FAIL"));
    ok = ok && job__json_put(j, "explained", ex != NULL ? job__explain_json(ex) : json_null());
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}
