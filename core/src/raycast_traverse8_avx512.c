/* The 8-wide kernels with AVX-512 (F and VL): the AVX2 row tests, with the entered mask
 * read straight from a mask register (raycast_box.h). Built with -mavx512f -mavx512vl
 * and -ffp-contract=off, run only when the CPU has both (ray__isa_best). */
#include "raycast_box.h"
#include "tri_watertight4.h"

#if defined(__AVX512F__) && defined(__AVX512VL__)
#define RAYW_NODE_T                     ray__node8
#define RAYW_NODE(rb, i)                (&(rb)->nodes8[i])
#define RAYW_BOX_RAY_T                  ray__box_ray
#define RAYW_BOX_SETUP(r, aux, br)      ray__box_setup(r, aux, br)
#define RAYW_BOX(br, n, tmin, tmax, tn) ray__box8(br, n, tmin, tmax, tn)
#define RAYW_INTERSECT                  ray__intersect8_avx512
#define RAYW_OCCLUDED                   ray__occluded8_avx512
#define RAYW_TRI_CLOSEST                ray__tri_closest4
#define RAYW_TRI_ANY                    ray__tri_any4
#include "raycast_traverse_body.h"
#else
/* Not built for this set (another architecture): ray__isa_best never picks these. */
bool ray__intersect8_avx512(const ray_bvh *rb, const ray *r, const ray__aux *aux,
                          ray__entry *stack, ray_hit *hit, ray_counters *cnt) {
    return ray__intersect8_sse2(rb, r, aux, stack, hit, cnt);
}
bool ray__occluded8_avx512(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                         ray_counters *cnt) {
    return ray__occluded8_sse2(rb, r, aux, stack, cnt);
}
#endif
