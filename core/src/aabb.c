/* AABB operations that are not worth inlining. */
#include "core/aabb.h"

#include <math.h>

int aabb_longest_axis(const aabb *b) {
    double e0 = (double)b->max[0] - (double)b->min[0];
    double e1 = (double)b->max[1] - (double)b->min[1];
    double e2 = (double)b->max[2] - (double)b->min[2];
    if (e0 >= e1 && e0 >= e2) {
        return 0;
    }
    return e1 >= e2 ? 1 : 2;
}

bool aabb_is_finite(const aabb *b) {
    for (int k = 0; k < 3; ++k) {
        if (!isfinite(b->min[k]) || !isfinite(b->max[k])) {
            return false;
        }
    }
    return true;
}

bool aabb_contains(const aabb *outer, const aabb *inner) {
    for (int k = 0; k < 3; ++k) {
        if (inner->min[k] < outer->min[k] || inner->max[k] > outer->max[k]) {
            return false;
        }
    }
    return true;
}

bool aabb_equal(const aabb *a, const aabb *b) {
    for (int k = 0; k < 3; ++k) {
        if (a->min[k] != b->min[k] || a->max[k] != b->max[k]) {
            return false;
        }
    }
    return true;
}
