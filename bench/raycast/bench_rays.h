/* The benchmark's rays: a pinhole camera inside the scene's bounds, and shadow rays from
 * the primary hit points to a point light inside the bounds. */
#ifndef BENCH_RAYS_H
#define BENCH_RAYS_H

#include "core/aabb.h"
#include "core/raycast.h"

#include <stddef.h>
#include <stdint.h>

/* The camera sits at the box centre and looks along the fixed direction (1, -0.1, 0.15),
 * y up, 70 degrees horizontal field of view. Rays come in 8x8 pixel tiles (tile rows
 * top to bottom, tiles left to right, pixels row by row inside a tile), so that eight
 * consecutive rays are one row of a tile: the order a tiled renderer traces, and what
 * Embree's 8-wide packets get. Fills rays[w*h] (w and h multiples of 8). */
/* The camera's frame: origin (the box centre), unit view direction, unit right (u) and
 * up (v) axes, and the half-extents of the image plane at distance 1 (tan of half the
 * field of view across, tx * h / w down). Pixel (i, j) looks along
 * dir + (2 (i + 0.5) / w - 1) tx u + (1 - 2 (j + 0.5) / h) ty v. */
typedef struct bench_camera {
    double org[3], dir[3], u[3], v[3];
    double tx, ty;
} bench_camera;

void bench_camera_basis(const aabb *bounds, uint32_t w, uint32_t h, bench_camera *cam);

/* The index of pixel (i, j) in bench_primary_rays' tile order. */
size_t bench_pixel_index(uint32_t w, uint32_t i, uint32_t j);

void bench_primary_rays(const aabb *bounds, uint32_t w, uint32_t h, ray *rays);

/* The light: box centre + (0.1, 0.3, 0.05) * extent. */
void bench_light(const aabb *bounds, float light[3]);

/* One shadow ray per primary hit, in the primary rays' order: from the hit point
 * towards the light, window [1e-3, dist - 1e-3] (POV-Ray's shadow tolerances).
 * Returns the number written to shadow (capacity n). */
size_t bench_shadow_rays(const ray *primary, const ray_hit *hits, size_t n, const float light[3],
                         ray *shadow);

#endif
