/* The kernels of the 4-wide flattened BVH: the four child boxes of a node tested at once
 * (SSE2, the x86-64 baseline, or plain C; raycast_box.h), the traversal of
 * raycast_traverse_body.h. */
#include "raycast_box.h"

#define RAYW_NODE_T                     ray__node4
#define RAYW_NODE(rb, i)                (&(rb)->nodes4[i])
#define RAYW_BOX_RAY_T                  ray__box_ray
#define RAYW_BOX_SETUP(r, aux, br)      ray__box_setup(r, aux, br)
#define RAYW_BOX(br, n, tmin, tmax, tn) ray__box4(br, n, tmin, tmax, tn)
#define RAYW_INTERSECT                  ray__intersect4
#define RAYW_OCCLUDED                   ray__occluded4
#include "raycast_traverse_body.h"
