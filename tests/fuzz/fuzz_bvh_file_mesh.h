/* The fixed mesh the bvh_file fuzz target decodes against, shared with its seed writer
 * (make_bvh_file_corpus.c) so that the seeds carry this mesh's fingerprint. 24 small
 * triangles at pseudo-random places on a 1/8 grid (a fixed LCG, so every build makes the
 * same mesh and the same hash); two of them identical, so trees with equal boxes occur. */
#ifndef BO_FUZZ_BVH_FILE_MESH_H
#define BO_FUZZ_BVH_FILE_MESH_H

#include "core/mesh.h"

#include <stdint.h>

#define FUZZ_BVH_FILE_N_TRIANGLES 24u

static inline mesh *fuzz_bvh_file_mesh(void) {
    float pos[9 * FUZZ_BVH_FILE_N_TRIANGLES];
    uint32_t idx[3 * FUZZ_BVH_FILE_N_TRIANGLES];
    uint32_t s = 12345u;
    for (uint32_t t = 0; t < FUZZ_BVH_FILE_N_TRIANGLES; ++t) {
        float base[3];
        for (int k = 0; k < 3; ++k) {
            s = s * 1664525u + 1013904223u;
            base[k] = (float)(s >> 24) / 8.0f; /* 0 .. 31.875 */
        }
        for (int v = 0; v < 3; ++v) {
            for (int k = 0; k < 3; ++k) {
                pos[9 * t + 3 * v + k] = base[k] + (v == k + 1 || (v == 2 && k == 2) ? 1.0f : 0.0f);
            }
            idx[3 * t + v] = 3 * t + v;
        }
    }
    for (int i = 0; i < 9; ++i) {
        pos[9 * 1 + i] = pos[i]; /* triangle 1 is triangle 0 */
    }
    mesh *m = NULL;
    if (mesh_create(pos, 3 * FUZZ_BVH_FILE_N_TRIANGLES, idx, FUZZ_BVH_FILE_N_TRIANGLES, &m, NULL) !=
        BO_OK) {
        return NULL;
    }
    return m;
}

#endif
