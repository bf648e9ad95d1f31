/* The 8-wide kernels on the x86-64 baseline: each row of eight child bounds is tested as
 * two SSE halves (plain C off x86). The portable fallback of the AVX2 and AVX-512
 * kernels, with the same hits. */
#include "raycast_box.h"

#define RAYW_NODE_T                     ray__node8
#define RAYW_NODE(rb, i)                (&(rb)->nodes8[i])
#define RAYW_BOX_RAY_T                  ray__box_ray
#define RAYW_BOX_SETUP(r, aux, br)      ray__box_setup(r, aux, br)
#define RAYW_BOX(br, n, tmin, tmax, tn) ray__box8(br, n, tmin, tmax, tn)
#define RAYW_INTERSECT                  ray__intersect8_sse2
#define RAYW_OCCLUDED                   ray__occluded8_sse2
#include "raycast_traverse_body.h"
