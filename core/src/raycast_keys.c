/* ray_bvh_set_keys: the per-slot keys and the per-child key ranges that let a keyed
 * query skip every subtree without a key in its range. */
#include "core/raycast.h"

#include "raycast_internal.h"

#include <stdlib.h>

static const uint32_t *node_refs(const ray_bvh *rb, uint32_t node, const uint32_t **count) {
    if (rb->width == 8) {
        *count = rb->nodes8[node].count;
        return rb->nodes8[node].ref;
    }
    if (rb->width == 4) {
        *count = rb->nodes4[node].count;
        return rb->nodes4[node].ref;
    }
    *count = rb->nodes[node].count;
    return rb->nodes[node].ref;
}

bo_status ray_bvh_set_keys(ray_bvh *rb, const uint32_t *prim_key, bo_error *err) {
    size_t n_child = (size_t)rb->n_nodes * rb->width;
    uint32_t *slot_key = malloc((rb->n_tris > 0 ? rb->n_tris : 1) * sizeof *slot_key);
    uint32_t *lo = malloc(n_child * sizeof *lo);
    uint32_t *hi = malloc(n_child * sizeof *hi);
    if (slot_key == NULL || lo == NULL || hi == NULL) {
        free(slot_key);
        free(lo);
        free(hi);
        return bo_error_set(err, BO_ERR_NOMEM, "ray_bvh_set_keys: no memory for %u nodes",
                            rb->n_nodes);
    }
    for (uint32_t s = 0; s < rb->n_tris; ++s) {
        slot_key[s] = prim_key[rb->tris[s].prim_idx];
    }
    /* Preorder: a node's inner children come after it, so one backward pass sees every
     * child's range before its parent's. */
    for (uint32_t node = rb->n_nodes; node-- > 0;) {
        const uint32_t *count;
        const uint32_t *ref = node_refs(rb, node, &count);
        for (uint32_t c = 0; c < rb->width; ++c) {
            uint32_t l = UINT32_MAX, h = 0; /* empty until a key is seen */
            if (count[c] == RAY__INNER) {
                for (uint32_t g = 0; g < rb->width; ++g) {
                    size_t i = (size_t)ref[c] * rb->width + g;
                    l = lo[i] < l ? lo[i] : l;
                    h = hi[i] > h ? hi[i] : h;
                }
            } else {
                for (uint32_t s = ref[c]; s < ref[c] + count[c]; ++s) {
                    l = slot_key[s] < l ? slot_key[s] : l;
                    h = slot_key[s] > h ? slot_key[s] : h;
                }
            }
            lo[(size_t)node * rb->width + c] = l;
            hi[(size_t)node * rb->width + c] = h;
        }
    }
    free(rb->slot_key);
    free(rb->key_lo);
    free(rb->key_hi);
    rb->slot_key = slot_key;
    rb->key_lo = lo;
    rb->key_hi = hi;
    return BO_OK;
}
