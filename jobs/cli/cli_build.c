/* `bvhopt build FILE [options]`: import, build (optionally collapse), validate, report as
 * text or as one JSON object. Also the text report that `bvhopt main` prints. */
#include "build_run.h"
#include "cli_bvh.h"
#include "cli_internal.h"
#include "json_put.h"

#include <jansson.h>
#include <stdlib.h>
#include <string.h>

#define MAX_LEAF_LIMIT 65536u

typedef struct build_options {
    job__build_spec spec;
    job__cli_build_flags flags;
    bool json;
    const char *tree_path; /* -o: write the tree there; NULL = no file */
} build_options;

static int usage_fail(const job_cli_io *io, const char *cmd, const char *msg, const char *arg) {
    if (arg) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: %s, got '%s'", cmd, msg, arg);
    }
    return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: %s", cmd, msg);
}

static int missing_value(const job_cli_io *io, const char *cmd, const char *option) {
    return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: %s needs a value", cmd, option);
}

int job__cli_build_option(const char *cmd, int argc, char **argv, int *i, const job_cli_io *io,
                          job__build_spec *s, job__cli_build_flags *flags) {
    const char *v = NULL;
    if (job__cli_option(argc, argv, i, "--builder", &v)) {
        if (!v) {
            return missing_value(io, cmd, "--builder");
        }
        if (!bvh_builder_parse(v, &s->build.builder)) {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 "%s: unknown builder '%s' (expected median, sweep or binned)", cmd,
                                 v);
        }
    } else if (job__cli_option(argc, argv, i, "--bins", &v)) {
        if (!v) {
            return missing_value(io, cmd, "--bins");
        }
        if (!job__cli_parse_u32(v, 2, 256, &s->build.n_bins)) {
            return usage_fail(io, cmd, "--bins must be an integer in 2..256", v);
        }
        flags->bins_set = true;
    } else if (job__cli_option(argc, argv, i, "--max-leaf", &v)) {
        if (!v) {
            return missing_value(io, cmd, "--max-leaf");
        }
        if (!job__cli_parse_u32(v, 1, MAX_LEAF_LIMIT, &s->max_leaf_size)) {
            return usage_fail(io, cmd, "--max-leaf must be an integer in 1..65536", v);
        }
        flags->max_leaf_set = true;
    } else if (job__cli_option(argc, argv, i, "--ct", &v)) {
        if (!v) {
            return missing_value(io, cmd, "--ct");
        }
        if (!job__cli_parse_positive(v, &s->cost.ct)) {
            return usage_fail(io, cmd, "--ct must be a positive number", v);
        }
    } else if (job__cli_option(argc, argv, i, "--ci", &v)) {
        if (!v) {
            return missing_value(io, cmd, "--ci");
        }
        if (!job__cli_parse_positive(v, &s->cost.ci)) {
            return usage_fail(io, cmd, "--ci must be a positive number", v);
        }
    } else if (strcmp(argv[*i], "--collapse") == 0) {
        s->collapse = true;
    } else {
        return job__cli_library_option(cmd, argc, argv, i, io, &s->lib);
    }
    return 0;
}

int job__cli_build_options_check(const char *cmd, const job_cli_io *io, job__build_spec *spec,
                                 const job__cli_build_flags *flags) {
    if (!spec->path) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             "%s: missing FILE (usage: bvhopt %s FILE [options])", cmd, cmd);
    }
    if (flags->bins_set && spec->build.builder != BVH_BUILDER_BINNED) {
        return usage_fail(io, cmd, "--bins applies only to --builder binned", NULL);
    }
    if (flags->max_leaf_set && !spec->collapse) {
        return usage_fail(io, cmd, "--max-leaf applies only with --collapse", NULL);
    }
    if (spec->lib.n > 0 && !job__path_is_pov(spec->path)) {
        return usage_fail(io, cmd, "-L applies only to a .pov scene", spec->path);
    }
    if (spec->collapse && !flags->max_leaf_set) {
        bvh_collapse_config defaults;
        bvh_collapse_config_defaults(&defaults);
        spec->max_leaf_size = defaults.max_leaf_size;
    }
    return -1;
}

int job__cli_file_argument(const char *cmd, const job_cli_io *io, const char *arg,
                           const char **path) {
    if (arg[0] == '-' && arg[1] != '\0') {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             "%s: unknown option '%s' (try 'bvhopt --help')", cmd, arg);
    }
    if (*path) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: more than one FILE ('%s', '%s')", cmd,
                             *path, arg);
    }
    *path = arg;
    return -1;
}

/* Returns -1 when the options are fine, else the exit status (help included). */
static int parse_build_options(int argc, char **argv, const job_cli_io *io, build_options *o) {
    job__build_spec_defaults(&o->spec);
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        const char *v = NULL;
        int rc = job__cli_build_option("build", argc, argv, &i, io, &o->spec, &o->flags);
        if (rc < 0 && job__cli_option(argc, argv, &i, "--repeat", &v)) {
            if (!v) {
                return missing_value(io, "build", "--repeat");
            }
            rc = job__cli_parse_u32(v, 1, JOB_BUILD_MAX_REPEAT, &o->spec.repeat)
                     ? 0
                     : usage_fail(io, "build", "--repeat must be an integer in 1..10000", v);
        } else if (rc < 0) {
            rc = job__cli_tree_file_option("build", argc, argv, &i, io, "-o", &o->tree_path);
        }
        if (rc < 0 && job__cli_option(argc, argv, &i, "--threads", &v)) {
            if (!v) {
                return missing_value(io, "build", "--threads");
            }
            rc = job__cli_parse_u32(v, 1, 64, &o->spec.build.n_threads)
                     ? 0
                     : usage_fail(io, "build", "--threads must be an integer in 1..64", v);
        }
        if (rc >= 0) {
            if (rc != 0) {
                return rc;
            }
        } else if (strcmp(arg, "--json") == 0) {
            o->json = true;
        } else if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            job__cli_print_usage(io, "build");
            return JOB_CLI_EXIT_OK;
        } else if ((rc = job__cli_file_argument("build", io, arg, &o->spec.path)) >= 0) {
            return rc;
        }
    }
    return job__cli_build_options_check("build", io, &o->spec, &o->flags);
}

void job__cli_print_report(const job_cli_io *io, const job__build_spec *spec,
                           const job__build_result *res) {
    char policy[64];
    job__build_leaf_policy_text(spec, policy, sizeof policy);
    const bvh_stats *st = &res->stats;
    job__cli_print(io, "scene:      %s\n", spec->path);
    job__cli_print(io, "triangles:  %u (%u degenerate), %u vertices\n", mesh_n_triangles(res->mesh),
                   res->n_degenerate, mesh_n_vertices(res->mesh));
    if (spec->build.builder == BVH_BUILDER_BINNED) {
        job__cli_print(io, "builder:    binned, %u bins\n", spec->build.n_bins);
    } else {
        job__cli_print(io, "builder:    %s\n", bvh_builder_name(spec->build.builder));
    }
    job__cli_print(io, "leaves:     %s\n", policy);
    job__cli_print(io, "tree:       %u nodes (%u inner, %u leaves), depth %u, largest leaf %u\n",
                   st->n_nodes, st->n_inner, st->n_leaves, st->depth, st->max_leaf_size);
    job__cli_print(io, "SAH cost:   %.6f (C_T = %g, C_I = %g, leaves: %s)\n", res->sah_cost,
                   spec->cost.ct, spec->cost.ci, policy);
    job__cli_print(io, "time:       import %.4f s, build %.4f s", res->import_seconds,
                   res->build_seconds);
    if (res->n_builds > 1) {
        job__cli_print(io, " (median of %u)", res->n_builds);
    }
    if (spec->collapse) {
        job__cli_print(io, ", collapse %.4f s", res->collapse_seconds);
    }
    job__cli_print(io, ", validate %.4f s\n", res->validate_seconds);
}

static json_t *timings_array(const job__build_result *res) {
    json_t *arr = json_array();
    for (uint32_t i = 0; arr && i < res->n_builds; ++i) {
        if (json_array_append_new(arr, json_real(res->build_seconds_all[i])) != 0) {
            json_decref(arr);
            return NULL;
        }
    }
    return arr;
}

/* The --json report: one object, keys in a fixed order. NULL when out of memory. */
static json_t *report_json(const job__build_spec *spec, const job__build_result *res) {
    const bvh_stats *st = &res->stats;
    json_t *o = json_object();
    if (!o) {
        return NULL;
    }
    json_t *file = json_string(spec->path); /* NULL for a path that is not UTF-8 */
    bool ok = job__json_put(o, "file", file ? file : json_null());
    ok = ok && job__json_put(o, "triangles", json_integer(mesh_n_triangles(res->mesh)));
    ok = ok && job__json_put(o, "vertices", json_integer(mesh_n_vertices(res->mesh)));
    ok = ok && job__json_put(o, "degenerate_triangles", json_integer(res->n_degenerate));
    ok = ok && job__json_put(o, "builder", json_string(bvh_builder_name(spec->build.builder)));
    if (spec->build.builder == BVH_BUILDER_BINNED) {
        ok = ok && job__json_put(o, "bins", json_integer(spec->build.n_bins));
    }
    ok = ok && job__json_put(o, "leaf_policy",
                             json_string(spec->collapse ? "sah_collapse" : "one_per_leaf"));
    ok = ok && job__json_put(o, "max_leaf_size", json_integer(spec->max_leaf_size));
    ok = ok && job__json_put(o, "largest_leaf", json_integer(st->max_leaf_size));
    ok = ok && job__json_put(o, "nodes", json_integer(st->n_nodes));
    ok = ok && job__json_put(o, "inner_nodes", json_integer(st->n_inner));
    ok = ok && job__json_put(o, "leaves", json_integer(st->n_leaves));
    ok = ok && job__json_put(o, "depth", json_integer(st->depth));
    ok = ok && job__json_put(o, "sah_cost", json_real(res->sah_cost));
    ok = ok && job__json_put(o, "ct", json_real(spec->cost.ct));
    ok = ok && job__json_put(o, "ci", json_real(spec->cost.ci));
    ok = ok && job__json_put(o, "repeat", json_integer(res->n_builds));
    uint32_t threads = spec->build.n_threads > 1 ? spec->build.n_threads : 1;
    ok = ok && job__json_put(o, "threads", json_integer(threads));
    ok = ok && job__json_put(o, "build_seconds", json_real(res->build_seconds));
    ok = ok && job__json_put(o, "build_seconds_all", timings_array(res));
    ok = ok && job__json_put(o, "import_seconds", json_real(res->import_seconds));
    ok = ok && job__json_put(o, "collapse_seconds", json_real(res->collapse_seconds));
    ok = ok && job__json_put(o, "validate_seconds", json_real(res->validate_seconds));
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

static int print_json(const job_cli_io *io, const job__build_spec *spec,
                      const job__build_result *res) {
    return job__cli_print_json(io, report_json(spec, res));
}

int job__cli_build(int argc, char **argv, const job_cli_io *io) {
    build_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_build_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    job__build_result res;
    job__build_result_init(&res);
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job__build_import(&o.spec, &res, &err);
    if (st == BO_OK) {
        st = job__build_tree(&o.spec, &res, &err);
    }
    if (st == BO_OK) {
        st = job__build_collapse(&o.spec, &res, &err);
    }
    if (st == BO_OK && o.tree_path) {
        st = job__cli_tree_file_save(o.tree_path, &o.spec, NULL, &res, false, &err);
    }
    if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else {
        job__build_measure(&o.spec, &res);
        if (o.json) {
            rc = print_json(io, &o.spec, &res);
        } else {
            job__cli_print_report(io, &o.spec, &res);
            rc = JOB_CLI_EXIT_OK;
        }
    }
    job__build_result_release(&res);
    return rc;
}
