/* The report JSON of the explaining verdict and of one inspected pixel. */
#include "compare_explain.h"
#include "json_put.h"

#include <math.h>

/* A number, or null when not finite (JSON has no infinity or NaN). */
static json_t *real_or_null(double v) {
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *vec3(const double v[3]) {
    json_t *a = json_array();
    for (int k = 0; a != NULL && k < 3; ++k) {
        if (json_array_append_new(a, real_or_null(v[k])) != 0) {
            json_decref(a);
            a = NULL;
        }
    }
    return a;
}

static json_t *rgb3(const float v[3]) {
    double d[3] = {(double)v[0], (double)v[1], (double)v[2]};
    return vec3(d);
}

/* A scene index, or null for none. */
static json_t *index_or_null(uint32_t i) {
    return i == RENDER_NONE ? json_null() : json_integer(i);
}

static json_t *light_json(const render_light_probe *lp, uint32_t l) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "light", json_integer(l));
    ok = ok && job__json_put(j, "distance", json_real(lp->dist));
    ok = ok && job__json_put(j, "cos_angle", json_real(lp->cos_angle));
    ok = ok && job__json_put(j, "lit_side", json_boolean(lp->lit_side));
    ok = ok && job__json_put(j, "shadowless", json_boolean(lp->shadowless));
    ok = ok && job__json_put(j, "blocked", json_boolean(lp->blocked));
    if (lp->blocked) {
        json_t *b = json_object();
        ok = ok && b != NULL;
        ok = ok && job__json_put(b, "object", json_integer(lp->blocker_object));
        ok = ok && job__json_put(b, "instance", json_integer(lp->blocker_instance));
        ok = ok && job__json_put(b, "triangle", json_integer(lp->blocker_triangle));
        ok = ok && job__json_put(b, "depth", json_real(lp->blocker_depth));
        ok = ok && job__json_put(b, "found_by", json_string(lp->by_cache ? "cache" : "shadow_ray"));
        ok = ok && job__json_put(j, "blocker", b);
    } else {
        ok = ok && job__json_put(j, "blocker", json_null());
    }
    ok = ok && job__json_put(j, "diffuse", vec3(lp->diffuse));
    ok = ok && job__json_put(j, "phong", vec3(lp->phong));
    ok = ok && job__json_put(j, "specular", vec3(lp->specular));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

json_t *job__pixel_probe_json(const render_pixel_probe *p) {
    json_t *j = json_object(), *lights = json_array();
    bool ok = j != NULL && lights != NULL;
    ok = ok && job__json_put(j, "x", json_integer(p->x));
    ok = ok && job__json_put(j, "y", json_integer(p->y));
    ok = ok && job__json_put(j, "origin", vec3(p->origin));
    ok = ok && job__json_put(j, "direction", vec3(p->dir));
    ok = ok && job__json_put(j, "hit", json_boolean(p->hit));
    ok = ok && job__json_put(j, "object", index_or_null(p->object));
    ok = ok && job__json_put(j, "instance", index_or_null(p->instance));
    ok = ok && job__json_put(j, "mesh", index_or_null(p->mesh));
    ok = ok && job__json_put(j, "mesh_triangle", index_or_null(p->mesh_triangle));
    ok = ok && job__json_put(j, "triangle", index_or_null(p->triangle));
    if (p->hit) {
        ok = ok && job__json_put(j, "depth", json_real(p->depth));
        ok = ok && job__json_put(j, "point", vec3(p->point));
        ok = ok && job__json_put(j, "normal", vec3(p->normal));
        ok = ok && job__json_put(j, "normal_kind", json_string(p->smooth ? "smooth" : "face"));
        ok = ok && job__json_put(j, "same_depth_hits", json_integer(p->n_same_depth));
        ok = ok && job__json_put(j, "ambient", vec3(p->ambient));
        for (uint32_t l = 0; ok && l < p->n_lights; ++l) {
            json_t *lj = light_json(&p->lights[l], l);
            ok = lj != NULL && json_array_append_new(lights, lj) == 0;
        }
    }
    ok = ok && job__json_put(j, "lights", lights);
    lights = NULL;
    ok = ok && job__json_put(j, "rgb", rgb3(p->rgb));
    json_decref(lights);
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static const char *const class_names[JOB_PIXEL_CLASSES] = {"ok", "artefact", "tie",
                                                           "unexplained"};

/* A class: its count, up to JOB_EXPLAIN_LISTED positions (row by row) and the image. */
static json_t *class_json(const job__explain *ex, job__pixel_class c) {
    json_t *j = json_object(), *pos = json_array();
    bool ok = j != NULL && pos != NULL;
    uint32_t x0 = UINT32_MAX, y0 = UINT32_MAX, x1 = 0, y1 = 0, listed = 0;
    for (uint32_t y = 0; ok && y < ex->height; ++y) {
        for (uint32_t x = 0; ok && x < ex->width; ++x) {
            if (ex->cls[(size_t)y * ex->width + x] != c) {
                continue;
            }
            x0 = x < x0 ? x : x0;
            y0 = y < y0 ? y : y0;
            x1 = x > x1 ? x : x1;
            y1 = y > y1 ? y : y1;
            if (listed < JOB_EXPLAIN_LISTED) {
                ok = json_array_append_new(pos, json_pack("[ii]", (int)x, (int)y)) == 0;
                ++listed;
            }
        }
    }
    ok = ok && job__json_put(j, "count", json_integer((json_int_t)ex->count[c]));
    ok = ok && job__json_put(j, "pixels", pos);
    pos = NULL;
    ok = ok &&
         job__json_put(j, "bbox",
                       ex->count[c] > 0 ? json_pack("[iiii]", (int)x0, (int)y0, (int)x1, (int)y1)
                                        : json_null());
    ok = ok && job__json_put(j, "image",
                             ex->image_written[c] ? json_string(job__explain_image_name(c))
                                                  : json_null());
    json_decref(pos);
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static json_t *worst_json(const job__explain_pixel *w) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "x", json_integer(w->x));
    ok = ok && job__json_put(j, "y", json_integer(w->y));
    ok = ok && job__json_put(j, "error", real_or_null(w->error));
    ok = ok && job__json_put(j, "class", json_string(class_names[w->cls]));
    ok = ok && job__json_put(j, "ours", rgb3(w->ours));
    ok = ok && job__json_put(j, "reference", rgb3(w->ref));
    ok = ok && job__json_put(j, "povray_mode", w->retraced ? rgb3(w->povray_mode) : json_null());
    ok = ok && job__json_put(j, "ray", job__pixel_probe_json(&w->probe));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

json_t *job__explain_json(const job__explain *ex) {
    json_t *j = json_object(), *worst = json_array();
    bool ok = j != NULL && worst != NULL;
    ok = ok && job__json_put(j, "flagged", json_integer((json_int_t)ex->flagged));
    ok =
        ok && job__json_put(j, "retraced_with", ex->retraced ? json_string("povray") : json_null());
    ok = ok && job__json_put(j, "retraced_in_povray_order", json_boolean(ex->retraced_in_order));
    ok = ok && job__json_put(j, "tie_checked", json_integer((json_int_t)ex->tie_checked));
    ok = ok && job__json_put(j, "artefacts", class_json(ex, JOB_PIXEL_ARTEFACT));
    ok = ok && job__json_put(j, "ties", class_json(ex, JOB_PIXEL_TIE));
    ok = ok && job__json_put(j, "unexplained", class_json(ex, JOB_PIXEL_UNEXPLAINED));
    ok = ok && job__json_put(j, "nfail", json_integer((json_int_t)ex->nfail));
    ok = ok && job__json_put(j, "nwarn", json_integer((json_int_t)ex->nwarn));
    ok = ok && job__json_put(j, "mean_error", json_real(ex->mean_error));
    ok = ok && job__json_put(j, "verdict", json_string(ex->pass ? "PASS" : "FAIL"));
    ok = ok && job__json_put(j, "seconds", json_real(ex->seconds));
    for (uint32_t k = 0; ok && k < ex->n_worst; ++k) {
        json_t *w = worst_json(&ex->worst[k]);
        ok = w != NULL && json_array_append_new(worst, w) == 0;
    }
    ok = ok && job__json_put(j, "worst_pixels", worst);
    worst = NULL;
    json_decref(worst);
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}
