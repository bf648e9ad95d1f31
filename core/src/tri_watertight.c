/* The watertight ray/triangle test (Woop, Benthin, Wald: "Watertight Ray/Triangle
 * Intersection", JCGT 2(1), 2013), evaluated in double precision from float corners.
 *
 * The corners are translated to the ray origin, sheared and scaled so that the ray
 * becomes the +z axis, and the three 2D edge functions of the projected triangle decide
 * inside/outside. An edge function of the edge (P, Q) is always computed as
 * Q.x * P.y - Q.y * P.x from the same transformed corners, so the two triangles that
 * share an edge compute exactly negated values: a ray through the edge is inside one of
 * them or on the edge of both (a zero counts as inside). Double precision keeps the
 * products of 1e30 (and 1e-30) coordinates in range, so no fallback path is needed. */
#include "raycast_internal.h"

#include <math.h>

void ray__tri_setup(const float org[3], const float dir[3], ray__tri_ray *tr) {
    double d[3] = {(double)dir[0], (double)dir[1], (double)dir[2]};
    int kz = 0;
    if (fabs(d[1]) > fabs(d[kz])) {
        kz = 1;
    }
    if (fabs(d[2]) > fabs(d[kz])) {
        kz = 2;
    }
    int kx = kz == 2 ? 0 : kz + 1;
    int ky = kx == 2 ? 0 : kx + 1;
    if (d[kz] < 0.0) { /* keep the winding, so that det has a fixed meaning */
        int k = kx;
        kx = ky;
        ky = k;
    }
    for (int k = 0; k < 3; ++k) {
        tr->org[k] = (double)org[k];
    }
    tr->kx = kx;
    tr->ky = ky;
    tr->kz = kz;
    tr->sx = d[kx] / d[kz];
    tr->sy = d[ky] / d[kz];
    tr->sz = 1.0 / d[kz];
}

/* The edge functions and the scaled distance: hit when it returns true, with
 * t = t_num / det and barycentrics (eu, ev, ew) / det for the corners (v0, v1, v2). */
static inline bool edge_test(const ray__tri_ray *r, const float *p, double *t_num_out,
                             double *det_out, double *ev_out, double *ew_out) {
    const int kx = r->kx, ky = r->ky, kz = r->kz;
    const double ax0 = (double)p[kx] - r->org[kx], ay0 = (double)p[ky] - r->org[ky];
    const double az0 = (double)p[kz] - r->org[kz];
    const double bx0 = (double)p[3 + kx] - r->org[kx], by0 = (double)p[3 + ky] - r->org[ky];
    const double bz0 = (double)p[3 + kz] - r->org[kz];
    const double cx0 = (double)p[6 + kx] - r->org[kx], cy0 = (double)p[6 + ky] - r->org[ky];
    const double cz0 = (double)p[6 + kz] - r->org[kz];
    const double ax = ax0 - r->sx * az0, ay = ay0 - r->sy * az0;
    const double bx = bx0 - r->sx * bz0, by = by0 - r->sy * bz0;
    const double cx = cx0 - r->sx * cz0, cy = cy0 - r->sy * cz0;
    const double eu = cx * by - cy * bx;
    const double ev = ax * cy - ay * cx;
    if ((eu < 0.0 && ev > 0.0) || (eu > 0.0 && ev < 0.0)) {
        return false; /* opposite signs already: most misses end here, one edge sooner */
    }
    const double ew = bx * ay - by * ax;
    if ((eu < 0.0 || ev < 0.0 || ew < 0.0) && (eu > 0.0 || ev > 0.0 || ew > 0.0)) {
        return false;
    }
    const double det = eu + ev + ew;
    if (det == 0.0) { /* the ray lies in the triangle's plane, or a degenerate triangle */
        return false;
    }
    *t_num_out = r->sz * (eu * az0 + ev * bz0 + ew * cz0);
    *det_out = det;
    *ev_out = ev;
    *ew_out = ew;
    return true;
}

bool ray__tri_one(const ray__tri_ray *tr, const float *v, float tmin, float tmax, double *t,
                  double *u, double *v_out) {
    double t_num, det, ev, ew;
    if (!edge_test(tr, v, &t_num, &det, &ev, &ew)) {
        return false;
    }
    const double td = t_num / det + 0.0; /* + 0: t = -0 (origin in the plane) becomes +0 */
    const float tf = (float)td;
    if (!(tf >= tmin && tf <= tmax)) {
        return false;
    }
    *t = td;
    *u = ev / det;
    *v_out = ew / det;
    return true;
}

bool ray__tri_closest(const ray__tri_ray *tr, const ray__tri *tris, uint32_t n, float tmin,
                      ray_hit *best) {
    bool changed = false;
    for (uint32_t i = 0; i < n; ++i) {
        double t_num, det, ev, ew;
        if (!edge_test(tr, tris[i].v, &t_num, &det, &ev, &ew)) {
            continue;
        }
        const float tf = (float)(t_num / det) + 0.0f; /* -0 becomes +0 */
        if (!(tf >= tmin && tf <= best->t)) {
            continue;
        }
        if (tf == best->t && tris[i].prim_idx > best->prim_idx) {
            continue; /* exact tie: the lower id wins, whatever the visiting order */
        }
        best->t = tf;
        best->u = (float)(ev / det);
        best->v = (float)(ew / det);
        best->prim_idx = tris[i].prim_idx;
        changed = true;
    }
    return changed;
}

bool ray__tri_any(const ray__tri_ray *tr, const ray__tri *tris, uint32_t n, float tmin,
                  float tmax) {
    for (uint32_t i = 0; i < n; ++i) {
        double t_num, det, ev, ew;
        if (!edge_test(tr, tris[i].v, &t_num, &det, &ev, &ew)) {
            continue;
        }
        const float tf = (float)(t_num / det);
        if (tf >= tmin && tf <= tmax) {
            return true;
        }
    }
    return false;
}

bool ray__tri_degenerate(const float *v) {
    double e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = (double)v[3 + k] - (double)v[k];
        e2[k] = (double)v[6 + k] - (double)v[k];
    }
    double cx = e1[1] * e2[2] - e1[2] * e2[1];
    double cy = e1[2] * e2[0] - e1[0] * e2[2];
    double cz = e1[0] * e2[1] - e1[1] * e2[0];
    return cx == 0.0 && cy == 0.0 && cz == 0.0;
}

static bool triangle_intersect(const ray *r, const ray__tri_ray *tr, const float v0[3],
                               const float v1[3], const float v2[3], ray_hit *hit) {
    ray__hit_miss(hit);
    float tmin, tmax;
    if (!ray__prepare(r, &tmin, &tmax)) {
        return false;
    }
    float v[9];
    for (int k = 0; k < 3; ++k) {
        v[k] = v0[k];
        v[3 + k] = v1[k];
        v[6 + k] = v2[k];
    }
    if (ray__tri_degenerate(v)) {
        return false;
    }
    double t, u, w;
    if (!ray__tri_one(tr, v, tmin, tmax, &t, &u, &w)) {
        return false;
    }
    hit->t = (float)t;
    hit->u = (float)u;
    hit->v = (float)w;
    hit->prim_idx = 0;
    return true;
}

bool ray_triangle_intersect(const ray *r, const float v0[3], const float v1[3], const float v2[3],
                            ray_hit *hit) {
    ray__tri_ray tr;
    ray__tri_setup(r->org, r->dir, &tr);
    return triangle_intersect(r, &tr, v0, v1, v2, hit);
}

bool ray_triangle_intersect_precise(const ray_precise *rp, const float v0[3], const float v1[3],
                                    const float v2[3], ray_hit *hit) {
    ray r;
    ray__aux aux;
    if (!ray__aux_precise(rp, &r, &aux)) {
        ray__hit_miss(hit);
        return false;
    }
    return triangle_intersect(&r, &aux.tr, v0, v1, v2, hit);
}
