/* Tree files on the command line: the shared option, the read in place of the build and
 * the write after it. */
#include "cli_bvh.h"

#include "cli_internal.h"
#include "jobs/bvh_io.h"

#include <string.h>

int job__cli_tree_file_option(const char *cmd, int argc, char **argv, int *i, const job_cli_io *io,
                              const char *name, const char **path) {
    const char *v = NULL;
    bool hit = job__cli_option(argc, argv, i, name, &v);
    if (!hit && strcmp(name, "-o") == 0) {
        hit = job__cli_option(argc, argv, i, "--output", &v);
    }
    if (!hit) {
        return -1;
    }
    if (v == NULL || *v == '\0') {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: %s needs a tree file name", cmd, name);
    }
    *path = v;
    return 0;
}

int job__cli_tree_file_conflicts(const char *cmd, const job_cli_io *io, const char *option,
                                 bool builder_given, bool bins_given) {
    if (builder_given || bins_given) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             "%s: %s does not apply with %s: the tree is read, not built", cmd,
                             builder_given ? "--builder" : "--bins", option);
    }
    return -1;
}

int job__cli_tree_file_peek(const job_cli_io *io, const char *path, job__build_spec *spec,
                            bvh_file_meta *file) {
    bvh_file_info info;
    bo_error err;
    bo_error_clear(&err);
    if (job_bvh_read_file_info(path, &info, &err) != BO_OK) {
        return job__cli_fail_error(io, &err);
    }
    *file = info.meta;
    if (info.meta.builder != BVH_FILE_BUILDER_UNKNOWN) {
        spec->build.builder = (bvh_builder)info.meta.builder;
        if (info.meta.n_bins != 0) {
            spec->build.n_bins = info.meta.n_bins;
        }
    }
    return -1;
}

const char *job__cli_tree_builder_name(const job__build_spec *spec, const bvh_file_meta *file) {
    if (file != NULL && file->builder == BVH_FILE_BUILDER_UNKNOWN) {
        return "unknown";
    }
    return bvh_builder_name(spec->build.builder);
}

bool job__cli_tree_builder_binned(const job__build_spec *spec, const bvh_file_meta *file) {
    if (file != NULL && file->builder == BVH_FILE_BUILDER_UNKNOWN) {
        return false;
    }
    return spec->build.builder == BVH_BUILDER_BINNED;
}

bo_status job__cli_tree_file_load(const char *path, job__build_result *res, bool one_per_leaf,
                                  bo_error *err) {
    bvh_destroy(res->tree);
    res->tree = NULL;
    res->n_builds = 0;
    res->build_seconds = 0.0;
    /* Its own phase: reading, checking and decoding the file (the decoder validates the
     * tree against the mesh), in place of the build. */
    double t0 = job__build_now_seconds();
    bo_status st = job_bvh_read_file(path, res->mesh, &res->tree, NULL, err);
    res->load_seconds = job__build_now_seconds() - t0;
    if (st != BO_OK || !one_per_leaf) {
        return st;
    }
    bvh_stats stats;
    bvh_stats_compute(res->tree, &stats);
    if (stats.max_leaf_size > 1) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "%s: the tree has leaves of up to %u triangles (it was stored after "
                            "a leaf collapse); the optimizer needs one triangle per leaf: store "
                            "it without --collapse",
                            path, stats.max_leaf_size);
    }
    return BO_OK;
}

bo_status job__cli_tree_file_save(const char *path, const job__build_spec *spec,
                                  const bvh_file_meta *from, const job__build_result *res,
                                  bool optimized, bo_error *err) {
    bvh_file_meta meta;
    bvh_file_meta_defaults(&meta);
    if (from != NULL) {
        /* Not spec's builder: that is only the command line's default, which never built
         * this tree. */
        meta.builder = from->builder;
        meta.n_bins = from->n_bins;
    } else {
        meta.builder = (uint32_t)spec->build.builder;
        meta.n_bins = spec->build.builder == BVH_BUILDER_BINNED ? spec->build.n_bins : 0;
    }
    meta.cost = spec->cost;
    meta.collapsed = spec->collapse;
    meta.max_leaf_size = spec->collapse ? spec->max_leaf_size : 1;
    meta.optimized = optimized;
    return job_bvh_write_file(path, res->tree, res->mesh, &meta, err);
}
