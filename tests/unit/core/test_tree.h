/* A tree over a test mesh by one builder, checked to build: the one helper the core tests
 * share for it. */
#ifndef BO_TEST_TREE_H
#define BO_TEST_TREE_H

#include "check.h"
#include "core/build.h"

static inline bvh_tree *test_build_tree(const mesh *m, bvh_builder b) {
    bvh_build_config cfg;
    bvh_build_config_defaults(&cfg);
    cfg.builder = b;
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_build_mesh(m, &cfg, &t, &err), &err);
    return t;
}

#endif
