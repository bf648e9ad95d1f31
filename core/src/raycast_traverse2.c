/* The kernels of the binary flattened BVH (width 2): both child boxes of a node in one
 * slab test, four lanes at a time (min planes of both children, then max planes; SSE2,
 * the x86-64 baseline) or in plain C, the traversal of raycast_traverse_body.h. */
#include "raycast_internal.h"

#include <float.h>
#include <math.h>

/* RAY_NO_SSE forces the plain C path (to test it on x86-64). */
#if defined(__SSE2__) && !defined(RAY_NO_SSE)
#include <emmintrin.h>
#define RAY_SSE 1
#else
#define RAY_SSE 0
#endif

#define PAD RAY__PAD

/* Per-ray constants of the box test. */
typedef struct box_ray {
#if RAY_SSE
    __m128 org[3], inv[3], neg[3]; /* org lanes: the min planes' origin twice, the max's */
#else
    float org_near[3], org_far[3], inv[3];
    int near_off[3]; /* 0: near plane is the min (lanes 0, 1); 2: the max */
#endif
    float t_scale; /* box distances are t * t_scale (ray__box_dir_scale) */
} box_ray;

static void box_setup(const ray *r, const ray__aux *aux, box_ray *br) {
    float s = ray__box_dir_scale(r->dir, &br->t_scale);
    for (int k = 0; k < 3; ++k) {
        float inv = 1.0f / (r->dir[k] * s); /* +-inf for +-0 */
#if RAY_SSE
        br->org[k] = _mm_set_ps(aux->org_hi[k], aux->org_hi[k], aux->org_lo[k], aux->org_lo[k]);
        br->inv[k] = _mm_set1_ps(inv);
        br->neg[k] = _mm_castsi128_ps(_mm_set1_epi32(signbit(inv) ? -1 : 0));
#else
        br->inv[k] = inv;
        br->near_off[k] = signbit(inv) ? 2 : 0;
        br->org_near[k] = signbit(inv) ? aux->org_hi[k] : aux->org_lo[k];
        br->org_far[k] = signbit(inv) ? aux->org_lo[k] : aux->org_hi[k];
#endif
    }
}

/* Tests both children of n against [tmin, tmax]: bit c of the result is set when child c
 * is entered, and tn[c] is its entry distance. */
static inline int box2(const box_ray *br, const ray__node *n, float tmin, float tmax, float tn[4]) {
#if RAY_SSE
    __m128 near = _mm_set1_ps(tmin), far = _mm_set1_ps(tmax);
    for (int k = 0; k < 3; ++k) {
        __m128 t = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n->bounds[k]), br->org[k]), br->inv[k]);
        __m128 s = _mm_shuffle_ps(t, t, _MM_SHUFFLE(1, 0, 3, 2));
        t = _mm_or_ps(_mm_and_ps(br->neg[k], s), _mm_andnot_ps(br->neg[k], t));
        near = _mm_max_ps(t, near); /* NaN in t: keeps near */
        far = _mm_min_ps(t, far);
    }
    __m128 f = _mm_mul_ps(_mm_movehl_ps(far, far), _mm_set1_ps(PAD));
    _mm_storeu_ps(tn, near);
    return _mm_movemask_ps(_mm_cmple_ps(near, f)) & 3;
#else
    int mask = 0;
    for (int c = 0; c < 2; ++c) {
        float near = tmin, far = tmax;
        for (int k = 0; k < 3; ++k) {
            float lo = (n->bounds[k][c + br->near_off[k]] - br->org_near[k]) * br->inv[k];
            float hi = (n->bounds[k][c + 2 - br->near_off[k]] - br->org_far[k]) * br->inv[k];
            near = lo > near ? lo : near; /* NaN in lo: keeps near */
            far = hi < far ? hi : far;
        }
        tn[c] = near;
        mask |= (near <= far * PAD) << c;
    }
    return mask;
#endif
}

#define RAYW_NODE_T                     ray__node
#define RAYW_NODE(rb, i)                (&(rb)->nodes[i])
#define RAYW_BOX_RAY_T                  box_ray
#define RAYW_BOX_SETUP(r, aux, br)      box_setup(r, aux, br)
#define RAYW_BOX(br, n, tmin, tmax, tn) (unsigned)box2(br, n, tmin, tmax, tn)
#define RAYW_INTERSECT                  ray__intersect2
#define RAYW_OCCLUDED                   ray__occluded2
#include "raycast_traverse_body.h"
