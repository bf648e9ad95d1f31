/* The plain walk of a bvh_tree that finds the ray sample's camera hits (ray_sample.c):
 * no flattening, so making a sample costs only its rays. Private to core. */
#ifndef CORE_RAY_SAMPLE_INTERNAL_H
#define CORE_RAY_SAMPLE_INTERNAL_H

#include "bvh_internal.h"
#include "core/mesh.h"
#include "core/raycast.h"

#include <stdbool.h>
#include <stdint.h>

/* The deepest part of the tree one stack holds: deeper parts are walked by a nested
 * call (ray_sample_trace.c). */
#define RAY_SAMPLE__STACK 256u

/* The nearest hit of r through tree (raycast.h's hit: the same for any tree and any
 * traversal), into *hit (RAY_NO_HIT on a miss). */
bool ray_sample__nearest(const bvh_tree *tree, const mesh *m, const ray *r, ray_hit *hit);

#endif
