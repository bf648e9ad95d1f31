/* Object-median selection shared by the builders' fallbacks. */
#include "build_internal.h"

/* Total order: centroid on the axis, then primitive id, so the result is deterministic
 * even when many centroids coincide. */
static int key_less(const float *centroids, int axis, uint32_t a, uint32_t b) {
    float ca = centroids[3 * (size_t)a + (size_t)axis];
    float cb = centroids[3 * (size_t)b + (size_t)axis];
    return ca < cb || (ca == cb && a < b);
}

static void swap_u32(uint32_t *x, uint32_t *y) {
    uint32_t t = *x;
    *x = *y;
    *y = t;
}

void bvh__select_nth(uint32_t *idx, uint32_t begin, uint32_t end, uint32_t k,
                     const float *centroids, int axis) {
    /* Iterative Hoare-style quickselect with a median-of-three pivot; keys are distinct
     * (ties broken by id), so no three-way partition is needed. */
    uint32_t lo = begin, hi = end - 1;
    while (hi > lo) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (key_less(centroids, axis, idx[mid], idx[lo])) {
            swap_u32(&idx[mid], &idx[lo]);
        }
        if (key_less(centroids, axis, idx[hi], idx[lo])) {
            swap_u32(&idx[hi], &idx[lo]);
        }
        if (key_less(centroids, axis, idx[hi], idx[mid])) {
            swap_u32(&idx[hi], &idx[mid]);
        }
        uint32_t pivot = idx[mid];
        uint32_t i = lo, j = hi;
        for (;;) {
            while (key_less(centroids, axis, idx[i], pivot)) {
                ++i;
            }
            while (key_less(centroids, axis, pivot, idx[j])) {
                --j;
            }
            if (i >= j) {
                break;
            }
            swap_u32(&idx[i], &idx[j]);
            ++i;
            --j;
        }
        /* Now [lo, j] <= pivot <= [j+1, hi]. */
        if (k <= j) {
            hi = j;
        } else {
            lo = j + 1;
        }
    }
}

uint32_t bvh__split_object_median(uint32_t *idx, uint32_t begin, uint32_t end,
                                  const float *centroids, int axis) {
    uint32_t mid = begin + (end - begin) / 2;
    bvh__select_nth(idx, begin, end, mid, centroids, axis);
    return mid;
}
