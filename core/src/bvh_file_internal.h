/* Little-endian byte access and the fixed offsets of the bvh_file layout
 * (core/bvh_file.h), shared by its encoder and decoder. Private to core. */
#ifndef CORE_BVH_FILE_INTERNAL_H
#define CORE_BVH_FILE_INTERNAL_H

#include "core/bvh_file.h"

#include <stdint.h>
#include <string.h>

/* 0x89 "BVH" CR LF ^Z LF */
static const uint8_t bvh__file_magic[8] = {0x89, 0x42, 0x56, 0x48, 0x0D, 0x0A, 0x1A, 0x0A};

#define BVH__FILE_BYTE_ORDER    0x0A0B0C0Du
#define BVH__FILE_BYTE_SWAPPED  0x0D0C0B0Au
#define BVH__FILE_KNOWN_FLAGS   (BVH_FILE_FLAG_COLLAPSED | BVH_FILE_FLAG_OPTIMIZED)
#define BVH__FILE_CHECKSUM_SIZE 4u

/* Header field offsets. */
enum {
    BVH__OFF_MAGIC = 0,
    BVH__OFF_BYTE_ORDER = 8,
    BVH__OFF_VERSION = 12,
    BVH__OFF_FILE_SIZE = 16,
    BVH__OFF_HEADER_SIZE = 24,
    BVH__OFF_FLAGS = 28,
    BVH__OFF_N_TRIANGLES = 32,
    BVH__OFF_N_VERTICES = 36,
    BVH__OFF_MESH_HASH = 40,
    BVH__OFF_N_NODES = 48,
    BVH__OFF_N_ENTRIES = 52,
    BVH__OFF_ROOT = 56,
    BVH__OFF_BUILDER = 60,
    BVH__OFF_N_BINS = 64,
    BVH__OFF_MAX_LEAF = 68,
    BVH__OFF_CT = 72,
    BVH__OFF_CI = 80,
    BVH__OFF_SAH_COST = 88,
};

/* Node record field offsets. */
enum {
    BVH__NODE_BOX = 0,
    BVH__NODE_PARENT = 24,
    BVH__NODE_N_PRIMS = 28,
    BVH__NODE_A = 32,
    BVH__NODE_B = 36,
};

static inline void bvh__put_u32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline void bvh__put_u64(uint8_t *p, uint64_t v) {
    bvh__put_u32(p, (uint32_t)v);
    bvh__put_u32(p + 4, (uint32_t)(v >> 32));
}

static inline void bvh__put_f32(uint8_t *p, float f) {
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    bvh__put_u32(p, u);
}

static inline void bvh__put_f64(uint8_t *p, double d) {
    uint64_t u;
    memcpy(&u, &d, sizeof u);
    bvh__put_u64(p, u);
}

static inline uint32_t bvh__get_u32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static inline uint64_t bvh__get_u64(const uint8_t *p) {
    return (uint64_t)bvh__get_u32(p) | (uint64_t)bvh__get_u32(p + 4) << 32;
}

static inline float bvh__get_f32(const uint8_t *p) {
    uint32_t u = bvh__get_u32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static inline double bvh__get_f64(const uint8_t *p) {
    uint64_t u = bvh__get_u64(p);
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

/* The file size the header's counts imply (no overflow: the counts are u32). */
static inline uint64_t bvh__file_size_for(uint32_t n_nodes, uint32_t n_entries) {
    return (uint64_t)BVH_FILE_HEADER_SIZE + (uint64_t)BVH_FILE_NODE_SIZE * n_nodes +
           4u * (uint64_t)n_entries + BVH__FILE_CHECKSUM_SIZE;
}

/* Checks meta on its own (builder, bins, costs, leaf policy): BO_ERR_INVALID_ARG when
 * encoding, BO_ERR_PARSE when reading (status), naming the field. */
bo_status bvh__file_check_meta(const bvh_file_meta *meta, bo_status status, bo_error *err);

/* Checks that tree, which bvh_validate accepted, is at most BVH_FILE_MAX_DEPTH deep:
 * status (BO_ERR_LIMIT encoding, BO_ERR_PARSE reading) naming the first node found past
 * it, or BO_ERR_NOMEM. Linear; its stack is bounded by the cap, not the tree's size. */
bo_status bvh__file_check_depth(const bvh_tree *tree, bo_status status, bo_error *err);

#endif
