/* Fuzz target: builders, optimizer and collapse on triangle soups decoded from bytes.
 * Every 36 bytes are one triangle (nine float32s, so NaN, infinities, 1e+-30,
 * duplicates and coincident centroids all occur). A non-finite vertex must be
 * rejected by mesh_create; anything accepted must build, optimize and collapse into a
 * tree that bvh_validate accepts, with a finite cost that optimizing does not raise. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/build.h"
#include "core/collapse.h"
#include "core/cost.h"
#include "core/mesh.h"
#include "core/optimize.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define MAX_TRIANGLES 4096u

static void must(int cond) {
    if (!cond) {
        abort(); /* a crash is what the fuzzer reports */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size < 1) {
        return 0;
    }
    /* The first byte picks the builder and the selection measure. */
    uint8_t mode = data[0];
    data += 1;
    size -= 1;
    uint32_t n = (uint32_t)(size / 36);
    if (n > MAX_TRIANGLES) {
        n = MAX_TRIANGLES;
    }
    if (n == 0) {
        return 0;
    }
    float *pos = malloc(sizeof(float) * 9 * n);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * n);
    if (!pos || !idx) {
        free(pos);
        free(idx);
        return 0;
    }
    memcpy(pos, data, sizeof(float) * 9 * n);
    for (uint32_t i = 0; i < 3 * n; ++i) {
        idx[i] = i;
    }
    int finite = 1;
    for (uint32_t i = 0; i < 9 * n; ++i) {
        finite &= isfinite(pos[i]) != 0;
    }
    mesh *m = NULL;
    bo_status st = mesh_create(pos, 3 * n, idx, n, &m, NULL);
    must((st == BO_OK) == finite);
    free(pos);
    free(idx);
    if (st != BO_OK) {
        return 0;
    }
    bvh_build_config bc;
    bvh_build_config_defaults(&bc);
    bc.builder = (bvh_builder)(mode % 3);
    bvh_tree *t = NULL;
    must(bvh_build_mesh(m, &bc, &t, NULL) == BO_OK);
    must(bvh_validate_mesh(t, m, NULL) == BO_OK);
    double before = bvh_cost_sah(t, NULL);
    must(isfinite(before));
    bvh_optimize_config oc;
    bvh_optimize_config_defaults(&oc);
    oc.select = (bvh_select_measure)((mode / 3) % 3);
    oc.max_batches = 8;
    oc.validate_each_batch = true;
    must(bvh_optimize(t, &oc, NULL, NULL, NULL) == BO_OK);
    double after = bvh_cost_sah(t, NULL);
    must(isfinite(after) && after <= before * (1 + 1e-9));
    must(bvh_collapse(t, NULL, NULL) == BO_OK);
    must(bvh_validate_mesh(t, m, NULL) == BO_OK);
    must(isfinite(bvh_cost_sah(t, NULL)));
    bvh_destroy(t);
    mesh_destroy(m);
    return 0;
}
