/* Axis-aligned bounding boxes in float, with surface areas in double.
 *
 * Boxes are stored in float (they bound float32 vertex data exactly); every area and
 * cost is computed in double so that 1e30 coordinates do not overflow and 1e-30 ones do
 * not flush to zero. An empty box has min = +FLT_MAX and max = -FLT_MAX. */
#ifndef CORE_AABB_H
#define CORE_AABB_H

#include <float.h>
#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct aabb {
    float min[3];
    float max[3];
} aabb;

/* The empty box (identity of aabb_union). */
static inline aabb aabb_empty(void) {
    aabb b = {{FLT_MAX, FLT_MAX, FLT_MAX}, {-FLT_MAX, -FLT_MAX, -FLT_MAX}};
    return b;
}

static inline bool aabb_is_empty(const aabb *b) {
    return b->min[0] > b->max[0] || b->min[1] > b->max[1] || b->min[2] > b->max[2];
}

static inline aabb aabb_union(aabb a, aabb b) {
    aabb r;
    for (int k = 0; k < 3; ++k) {
        r.min[k] = a.min[k] < b.min[k] ? a.min[k] : b.min[k];
        r.max[k] = a.max[k] > b.max[k] ? a.max[k] : b.max[k];
    }
    return r;
}

static inline void aabb_grow_point(aabb *b, const float p[3]) {
    for (int k = 0; k < 3; ++k) {
        b->min[k] = p[k] < b->min[k] ? p[k] : b->min[k];
        b->max[k] = p[k] > b->max[k] ? p[k] : b->max[k];
    }
}

/* Surface area in double; 0 for an empty box. */
static inline double aabb_area(const aabb *b) {
    if (aabb_is_empty(b)) {
        return 0.0;
    }
    double dx = (double)b->max[0] - (double)b->min[0];
    double dy = (double)b->max[1] - (double)b->min[1];
    double dz = (double)b->max[2] - (double)b->min[2];
    return 2.0 * (dx * dy + dy * dz + dz * dx);
}

/* Half the surface area: the SAH only ever uses ratios, and this saves a multiply. */
static inline double aabb_half_area(const aabb *b) {
    double dx = (double)b->max[0] - (double)b->min[0];
    double dy = (double)b->max[1] - (double)b->min[1];
    double dz = (double)b->max[2] - (double)b->min[2];
    return dx * dy + dy * dz + dz * dx;
}

/* Area of the union of a and b without building it. */
static inline double aabb_union_area(const aabb *a, const aabb *b) {
    aabb u = aabb_union(*a, *b);
    return aabb_area(&u);
}

/* The centroid, computed as 0.5*min + 0.5*max so that it cannot overflow. */
static inline void aabb_centroid(const aabb *b, float out[3]) {
    for (int k = 0; k < 3; ++k) {
        out[k] = 0.5f * b->min[k] + 0.5f * b->max[k];
    }
}

/* Index (0, 1, 2) of the longest extent; ties go to the lower axis. */
int aabb_longest_axis(const aabb *b);

/* True when every bound of b is a finite number. */
bool aabb_is_finite(const aabb *b);

/* True when `inner` lies inside `outer` (bounds may touch). */
bool aabb_contains(const aabb *outer, const aabb *inner);

/* True when the two boxes have exactly the same bounds. */
bool aabb_equal(const aabb *a, const aabb *b);

#ifdef __cplusplus
}
#endif

#endif
