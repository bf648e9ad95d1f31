/* Tree files on the command line: `build` and `optimize` -o FILE write the tree,
 * `optimize --start FILE` and `render --bvh FILE` read one in place of the build.
 * Private to the jobs module. */
#ifndef JOBS_CLI_BVH_H
#define JOBS_CLI_BVH_H

#include "build_run.h"
#include "core/bvh_file.h"
#include "jobs/cli.h"

#include <stdbool.h>

/* Parses argv[*i] when it is the option `name` ("-o", "--start", "--bvh"; for "-o" also
 * "--output") with a file name into *path. Returns -1 when it is another word, 0 when it
 * was parsed, else the exit status of the usage error it printed ("CMD: ..."). */
int job__cli_tree_file_option(const char *cmd, int argc, char **argv, int *i, const job_cli_io *io,
                              const char *name, const char **path);

/* The usage error for --builder or --bins next to a tree that is read, not built (-1 when
 * neither was given). */
int job__cli_tree_file_conflicts(const char *cmd, const job_cli_io *io, const char *option,
                                 bool builder_given, bool bins_given);

/* Before the pipeline: reads the header of the tree file at path (everything but the
 * mesh is checked: a damaged file fails here, before the scene is loaded) into *file,
 * and takes its builder and bins into spec when the file names them (a file of an
 * unknown builder leaves spec's; the reports then say "unknown", see
 * job__cli_tree_builder_name). Returns -1 when fine, else the exit status of the
 * one-line error it printed. */
int job__cli_tree_file_peek(const job_cli_io *io, const char *path, job__build_spec *spec,
                            bvh_file_meta *file /* out */);

/* The builder's name for the reports: spec's when file is NULL (the tree was built) or
 * names a builder, "unknown" when the file does not say which builder made its tree. */
const char *job__cli_tree_builder_name(const job__build_spec *spec, const bvh_file_meta *file);

/* True when the reports should show bins: the builder is binned (file: as above). */
bool job__cli_tree_builder_binned(const job__build_spec *spec, const bvh_file_meta *file);

/* In place of job__build_tree: reads the tree at path for res->mesh (checked against the
 * mesh's fingerprint and validated) into res->tree; no build is timed (n_builds 0). With
 * one_per_leaf (the optimizer's input) a tree with a multi-triangle leaf is
 * BO_ERR_INVALID_ARG saying so. */
bo_status job__cli_tree_file_load(const char *path, job__build_result *res, bool one_per_leaf,
                                  bo_error *err);

/* Writes res->tree over res->mesh to path with spec's costs and leaf policy (collapsed
 * when spec->collapse) and `optimized`; the builder and bins are spec's when from is NULL
 * (the tree was built here), else those from names (a tree read from a file: its builder
 * carries over, unknown included). */
bo_status job__cli_tree_file_save(const char *path, const job__build_spec *spec,
                                  const bvh_file_meta *from, const job__build_result *res,
                                  bool optimized, bo_error *err);

#endif
