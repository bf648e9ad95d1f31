/* Ray generation for the raycaster benchmark (see bench_rays.h). */
#include "bench_rays.h"

#include <math.h>

static void normalize(double v[3]) {
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; ++k) {
        v[k] /= l;
    }
}

void bench_camera_basis(const aabb *bounds, uint32_t w, uint32_t h, bench_camera *cam) {
    double up[3] = {0.0, 1.0, 0.0};
    double *c = cam->org, *d = cam->dir, *u = cam->u, *v = cam->v;
    for (int k = 0; k < 3; ++k) {
        c[k] = 0.5 * (double)bounds->min[k] + 0.5 * (double)bounds->max[k];
    }
    d[0] = 1.0;
    d[1] = -0.1;
    d[2] = 0.15;
    normalize(d);
    u[0] = d[1] * up[2] - d[2] * up[1];
    u[1] = d[2] * up[0] - d[0] * up[2];
    u[2] = d[0] * up[1] - d[1] * up[0];
    normalize(u);
    v[0] = u[1] * d[2] - u[2] * d[1];
    v[1] = u[2] * d[0] - u[0] * d[2];
    v[2] = u[0] * d[1] - u[1] * d[0];
    cam->tx = tan(0.5 * 70.0 * 3.14159265358979323846 / 180.0);
    cam->ty = cam->tx * (double)h / (double)w;
}

void bench_primary_rays(const aabb *bounds, uint32_t w, uint32_t h, ray *rays) {
    bench_camera cam;
    bench_camera_basis(bounds, w, h, &cam);
    const double *c = cam.org, *d = cam.dir, *u = cam.u, *v = cam.v;
    double tx = cam.tx, ty = cam.ty;
    size_t n = 0;
    for (uint32_t ty0 = 0; ty0 < h; ty0 += 8) {
        for (uint32_t tx0 = 0; tx0 < w; tx0 += 8) {
            for (uint32_t j = ty0; j < ty0 + 8; ++j) {
                for (uint32_t i = tx0; i < tx0 + 8; ++i) {
                    double x = (2.0 * (i + 0.5) / w - 1.0) * tx;
                    double y = (1.0 - 2.0 * (j + 0.5) / h) * ty;
                    double dir[3];
                    for (int k = 0; k < 3; ++k) {
                        dir[k] = d[k] + x * u[k] + y * v[k];
                    }
                    normalize(dir);
                    ray *r = &rays[n++];
                    for (int k = 0; k < 3; ++k) {
                        r->org[k] = (float)c[k];
                        r->dir[k] = (float)dir[k];
                    }
                    r->tmin = 0.0f;
                    r->tmax = INFINITY;
                }
            }
        }
    }
}

void bench_light(const aabb *bounds, float light[3]) {
    const double f[3] = {0.1, 0.3, 0.05};
    for (int k = 0; k < 3; ++k) {
        double c = 0.5 * (double)bounds->min[k] + 0.5 * (double)bounds->max[k];
        light[k] = (float)(c + f[k] * ((double)bounds->max[k] - (double)bounds->min[k]));
    }
}

size_t bench_shadow_rays(const ray *primary, const ray_hit *hits, size_t n, const float light[3],
                         ray *shadow) {
    size_t m = 0;
    for (size_t i = 0; i < n; ++i) {
        if (hits[i].prim_idx == RAY_NO_HIT) {
            continue;
        }
        double p[3], l[3];
        for (int k = 0; k < 3; ++k) {
            p[k] = (double)primary[i].org[k] + (double)hits[i].t * (double)primary[i].dir[k];
            l[k] = (double)light[k] - p[k];
        }
        double dist = sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
        if (!(dist > 2e-3)) {
            continue;
        }
        ray *r = &shadow[m++];
        for (int k = 0; k < 3; ++k) {
            r->org[k] = (float)p[k];
            r->dir[k] = (float)(l[k] / dist);
        }
        r->tmin = 1e-3f;
        r->tmax = (float)(dist - 1e-3);
    }
    return m;
}

size_t bench_pixel_index(uint32_t w, uint32_t i, uint32_t j) {
    size_t tile = (size_t)(j / 8) * (w / 8) + i / 8;
    return tile * 64 + (size_t)(j % 8) * 8 + i % 8;
}
