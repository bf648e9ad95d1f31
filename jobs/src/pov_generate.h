/* Generators of stiff and extreme POV-Ray scenes, for testing builders, the optimizer and
 * the renderers against POV-Ray. Every scene starts with "#version 3.7;" and
 * "global_settings { assumed_gamma 1.0 }", has a camera and at least one light, and is
 * the same for the same kind, seed and size. The kinds (size is the detail knob):
 * - room:     a small detailed object (a bumpy sphere, size segments, radius 1) in a
 *             huge room (a box 10^4 across): 12 + 2 size (size - 1) triangles;
 * - far:      a terrain patch of size x size cells and four instanced octahedra, all
 *             at 10^5 from the origin (<60000, 0, 80000>): 2 size^2 + 32 triangles;
 * - slivers:  size needle triangles of height 1e-5 times their length, at random:
 *             size triangles;
 * - coplanar: size random triangles in the plane y = 0, overlapping, every fourth an
 *             exact copy of the one before: size triangles;
 * - hairball: size random thin strands (width 2e-3) in a unit ball: size triangles;
 * - axis:     an axis-aligned corridor along +z of size segments with an axis-aligned
 *             box in each, camera and light on the z axis: 20 size triangles.
 * Private to the jobs module. */
#ifndef JOBS_POV_GENERATE_H
#define JOBS_POV_GENERATE_H

#include "core/status.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

typedef enum pov__gen_kind {
    POV_GEN_ROOM,
    POV_GEN_FAR,
    POV_GEN_SLIVERS,
    POV_GEN_COPLANAR,
    POV_GEN_HAIRBALL,
    POV_GEN_AXIS,
    POV_GEN_COUNT
} pov__gen_kind;

/* "room", ... to a kind; false for an unknown name. */
bool pov__gen_kind_parse(const char *name, pov__gen_kind *out /* out */);
const char *pov__gen_kind_name(pov__gen_kind kind);

/* The sizes a kind accepts, and its default. */
void pov__gen_size_range(pov__gen_kind kind, uint32_t *min_size /* out */,
                         uint32_t *max_size /* out */, uint32_t *default_size /* out */);

/* Triangles in the scene of `kind` at `size` (the formulas above). */
uint64_t pov__gen_triangles(pov__gen_kind kind, uint32_t size);

/* Writes the scene to f (the stream is not checked: the caller checks it). BO_ERR_INVALID_ARG
 * for a size out of range, BO_ERR_NOMEM. */
bo_status pov__generate(FILE *f, pov__gen_kind kind, uint64_t seed, uint32_t size, bo_error *err);

#endif
