/* The 8-wide kernels with AVX2: one 256-bit load, subtract and multiply per row of eight
 * child bounds (raycast_box.h). Built with -mavx2 and -ffp-contract=off (no fused
 * multiply-add may change a rounding), run only when the CPU has AVX2 (ray__isa_best). */
#include "raycast_box.h"
#include "tri_watertight4.h"

#if defined(__AVX2__)
#define RAYW_NODE_T                     ray__node8
#define RAYW_NODE(rb, i)                (&(rb)->nodes8[i])
#define RAYW_BOX_RAY_T                  ray__box_ray
#define RAYW_BOX_SETUP(r, aux, br)      ray__box_setup(r, aux, br)
#define RAYW_BOX(br, n, tmin, tmax, tn) ray__box8(br, n, tmin, tmax, tn)
#define RAYW_INTERSECT                  ray__intersect8_avx2
#define RAYW_OCCLUDED                   ray__occluded8_avx2
#define RAYW_TRI_CLOSEST                ray__tri_closest4
#define RAYW_TRI_ANY                    ray__tri_any4
#include "raycast_traverse_body.h"
#else
/* Not built for this set (another architecture): ray__isa_best never picks these. */
bool ray__intersect8_avx2(const ray_bvh *rb, const ray *r, const ray__aux *aux,
                          ray__entry *stack, ray_hit *hit, ray_counters *cnt) {
    return ray__intersect8_sse2(rb, r, aux, stack, hit, cnt);
}
bool ray__occluded8_avx2(const ray_bvh *rb, const ray *r, const ray__aux *aux, ray__entry *stack,
                         ray_counters *cnt) {
    return ray__occluded8_sse2(rb, r, aux, stack, cnt);
}
#endif
