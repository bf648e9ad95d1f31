/* Packets of coherent rays on a ray_bvh: up to eight rays walk the tree together (the
 * primary rays of one row of a tile, the shadow rays of that row towards one point
 * light), so that each node is fetched, ordered and pushed once for the packet instead
 * of once per ray.
 *
 * Results: every ray gets exactly, bit for bit, what the single-ray query of raycast.h
 * gives it (t, u, v, prim_idx; occluded flags), whatever the packet's coherence, tree
 * width or instruction set. That holds by construction: each ray keeps its own window
 * [tmin, tmax], its own best t (which culls boxes and stack entries for that ray alone)
 * and its own box-test constants, the box tests are the single-ray ones lane by lane,
 * and leaves run the single-ray triangle test. Since the closest hit is defined by the
 * smallest t and then the lowest id, the visiting order cannot change it.
 *
 * Coherence only decides the speed: an incoherent packet (random directions) is still
 * correct, it just splits into lanes that share few nodes. Packets pay off for widths 8
 * and 4; a width-2 ray_bvh traces the rays one by one (the same results).
 *
 * Counters (ray_counters): node_visits counts, at each inner node a packet fetches, the
 * rays still active there (each tests the node's child boxes), and tri_tests one per ray
 * and triangle, as the single-ray queries count them, so the two are comparable (a ray
 * in a packet may visit a few nodes its single-ray traversal culls).
 *
 * Thread safety as for raycast.h: any number of threads may trace packets at once. */
#ifndef CORE_RAYCAST_PACKET_H
#define CORE_RAYCAST_PACKET_H

#include "core/raycast.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Rays per packet: the 8 lanes of an AVX2 register. */
#define RAY_PACKET_SIZE 8u

/* ray_bvh_intersect_query(rb, &rays[i], q, &hits[i], cnt) for each of rays[0..n), hits
 * always written. q (NULL: defaults) is shared by the rays: keyed queries run in
 * packets, and so does a custom q->test, called for each ray and triangle with the same
 * q->test_ctx (its arguments do not say which ray is being tested, so a test that needs
 * its ray, such as one whose context holds the ray, takes packets of n = 1). Each group
 * of RAY_PACKET_SIZE consecutive rays is one packet: n is typically 1..8, any n works.
 * cnt may be NULL. */
void ray_bvh_intersect_packet(const ray_bvh *rb, const ray_precise *rays, uint32_t n,
                              const ray_query *q, ray_hit *hits /* out */, ray_counters *cnt);

/* ray_bvh_occluded for each of rays[0..n): occluded[i] = 1 or 0. A ray stops when its
 * first hit is found, the packet when all of its rays have stopped or the tree is
 * exhausted. Packets of RAY_PACKET_SIZE consecutive rays as above; cnt may be NULL. */
void ray_bvh_occluded_packet(const ray_bvh *rb, const ray *rays, uint32_t n,
                             uint8_t *occluded /* out */, ray_counters *cnt);

/* ray_bvh_intersect_batch traced in packets: groups of RAY_PACKET_SIZE consecutive rays
 * (rays[8k .. 8k+8)) are packets, so order the rays by tile rows (bench_primary_rays
 * does). The work items of cfg->chunk_rays rays are rounded up to a multiple of the
 * packet size. hits[i] is exactly ray_bvh_intersect's hit for rays[i], for any thread
 * count and chunk size; total (NULL allowed) has the batch's counters added (node
 * visits per packet, see above). Errors as ray_bvh_intersect_batch: BO_ERR_INVALID_ARG
 * for a bad config or NULL arrays with n_rays > 0, BO_ERR_LIMIT for more than 1024
 * threads, BO_ERR_NOMEM. */
bo_status ray_bvh_intersect_batch_packets(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                          const ray_batch_config *cfg, ray_hit *hits /* out */,
                                          ray_counters *total, bo_error *err);

/* ray_bvh_occluded_batch traced in packets, as ray_bvh_intersect_batch_packets. */
bo_status ray_bvh_occluded_batch_packets(const ray_bvh *rb, const ray *rays, size_t n_rays,
                                         const ray_batch_config *cfg,
                                         uint8_t *occluded /* out */, ray_counters *total,
                                         bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
