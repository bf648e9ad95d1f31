/* `bvhopt optimize FILE [options]`: import, build (one triangle per leaf), optimize with
 * bvh_optimize, optionally SAH-collapse, validate, and report as text or as one JSON
 * object; --trace writes the full cost-over-time series. Also the optimizer summary
 * that `bvhopt main` prints. */
#include "cli_bvh.h"
#include "cli_internal.h"
#include "cli_interrupt.h"
#include "cli_progress.h"
#include "json_put.h"
#include "optimize_run.h"
#include "trace_file.h"

#include <jansson.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CMD "optimize"
/* --json carries at most this many trace points (bvh_trace_decimate); --trace has all. */
#define JSON_TRACE_POINTS 300u
#define SEED_MAX          ((uint64_t)INT64_MAX) /* what a JSON integer holds */

typedef struct optimize_options {
    job__build_spec spec;
    job__cli_build_flags flags;
    bvh_optimize_config cfg; /* the user's settings; cost and collapse come from spec */
    const char *trace_path;  /* NULL: no --trace */
    bool json;
    const char *tree_path;    /* -o: write the final tree there; NULL = no file */
    const char *start_path;   /* --start: optimize this stored tree instead of building */
    bvh_file_meta start_meta; /* --start: the file's header (its builder for the reports) */
    bool builder_given;       /* --builder, which --start excludes */
} optimize_options;

static int usage_fail(const job_cli_io *io, const char *msg, const char *arg) {
    return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s, got '%s'", msg, arg);
}

/* Parses the value of one optimizer option; returns 0 or the exit status. */
static int parse_optimizer_value(const job_cli_io *io, const char *option, const char *v,
                                 optimize_options *o) {
    bvh_optimize_config *c = &o->cfg;
    job__trace_format format;
    if (strcmp(option, "--select") == 0) {
        if (!bvh_select_measure_parse(v, &c->select)) {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 CMD ": unknown --select '%s' (expected combined, area or random)",
                                 v);
        }
    } else if (strcmp(option, "--batch") == 0) {
        if (!job__cli_parse_positive(v, &c->batch_fraction) || c->batch_fraction > 1.0) {
            return usage_fail(io, "--batch must be a number in (0, 1]", v);
        }
    } else if (strcmp(option, "--time-limit") == 0) {
        if (!job__cli_parse_non_negative(v, &c->time_limit)) {
            return usage_fail(io, "--time-limit must be a number of seconds >= 0", v);
        }
    } else if (strcmp(option, "--max-batches") == 0) {
        if (!job__cli_parse_u32(v, 0, UINT32_MAX, &c->max_batches)) {
            return usage_fail(io, "--max-batches must be an integer >= 0", v);
        }
    } else if (strcmp(option, "--target-cost") == 0) {
        if (!job__cli_parse_positive(v, &c->target_cost)) {
            return usage_fail(io, "--target-cost must be a positive number", v);
        }
    } else if (strcmp(option, "--converge") == 0) {
        if (!job__cli_parse_u32(v, 0, UINT32_MAX, &c->converge_batches)) {
            return usage_fail(io, "--converge must be an integer >= 0", v);
        }
    } else if (strcmp(option, "--random-after") == 0) {
        if (!job__cli_parse_u32(v, 0, UINT32_MAX, &c->random_after)) {
            return usage_fail(io, "--random-after must be an integer >= 0", v);
        }
    } else if (strcmp(option, "--seed") == 0) {
        if (!job__cli_parse_u64(v, 0, SEED_MAX, &c->seed)) {
            return usage_fail(io, "--seed must be an integer in 0..9223372036854775807", v);
        }
    } else { /* --trace */
        if (!job__trace_format_from_path(v, &format)) {
            return usage_fail(io, "--trace FILE must end in .csv or .json", v);
        }
        o->trace_path = v;
    }
    return 0;
}

/* Returns -1 when argv[*i] is no optimizer option, 0 when it was parsed, else the exit
 * status. */
static int parse_optimizer_option(int argc, char **argv, int *i, const job_cli_io *io,
                                  optimize_options *o) {
    static const char *const names[] = {"--select",       "--batch",       "--time-limit",
                                        "--max-batches",  "--target-cost", "--converge",
                                        "--random-after", "--seed",        "--trace"};
    for (size_t n = 0; n < sizeof names / sizeof names[0]; ++n) {
        const char *v = NULL;
        if (job__cli_option(argc, argv, i, names[n], &v)) {
            if (!v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s needs a value", names[n]);
            }
            return parse_optimizer_value(io, names[n], v, o);
        }
    }
    return -1;
}

/* --threads N: returns -1 when argv[*i] is not it, 0 when parsed, else the exit status. */
static int parse_threads(int argc, char **argv, int *i, const job_cli_io *io, optimize_options *o) {
    const char *v = NULL;
    if (!job__cli_option(argc, argv, i, "--threads", &v)) {
        return -1;
    }
    if (!v) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": --threads needs a value");
    }
    if (!job__cli_parse_u32(v, 1, 64, &o->cfg.threads)) {
        return usage_fail(io, "--threads must be an integer in 1..64", v);
    }
    return 0;
}

/* Returns -1 when the options are fine, else the exit status (help included). */
static int parse_optimize_options(int argc, char **argv, const job_cli_io *io,
                                  optimize_options *o) {
    job__build_spec_defaults(&o->spec);
    bvh_optimize_config_defaults(&o->cfg);
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        o->builder_given |= strcmp(arg, "--builder") == 0 || strncmp(arg, "--builder=", 10) == 0;
        int rc = job__cli_build_option(CMD, argc, argv, &i, io, &o->spec, &o->flags);
        if (rc < 0) {
            rc = parse_optimizer_option(argc, argv, &i, io, o);
        }
        if (rc < 0) {
            rc = job__cli_tree_file_option(CMD, argc, argv, &i, io, "-o", &o->tree_path);
        }
        if (rc < 0) {
            rc = job__cli_tree_file_option(CMD, argc, argv, &i, io, "--start", &o->start_path);
        }
        if (rc >= 0) {
            if (rc != 0) {
                return rc;
            }
        } else if (strcmp(arg, "--json") == 0) {
            o->json = true;
        } else if (strcmp(arg, "--parallel") == 0) {
            o->cfg.parallel = true;
        } else if ((rc = parse_threads(argc, argv, &i, io, o)) >= 0) {
            if (rc != 0) {
                return rc;
            }
        } else if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            job__cli_print_usage(io, CMD);
            return JOB_CLI_EXIT_OK;
        } else if ((rc = job__cli_file_argument(CMD, io, arg, &o->spec.path)) >= 0) {
            return rc;
        }
    }
    int rc = job__cli_build_options_check(CMD, io, &o->spec, &o->flags);
    if (rc >= 0) {
        return rc;
    }
    if (o->cfg.converge_batches == 0 && !(o->cfg.time_limit > 0.0) && o->cfg.max_batches == 0) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": --converge 0 needs --time-limit or --max-batches, else the "
                                 "run never stops");
    }
    if (o->start_path) {
        rc = job__cli_tree_file_conflicts(CMD, io, "--start", o->builder_given, o->flags.bins_set);
        /* The stored tree's header, checked before the scene is read; its builder goes into
         * the report. */
        rc = rc >= 0 ? rc : job__cli_tree_file_peek(io, o->start_path, &o->spec, &o->start_meta);
        if (rc >= 0) {
            return rc;
        }
    }
    return -1;
}

void job__cli_print_optimize_summary(const job_cli_io *io, const job__build_spec *spec,
                                     const job__optimize_run *run) {
    char policy[64];
    job__build_leaf_policy_text(spec, policy, sizeof policy);
    const bvh_optimize_result *r = &run->result;
    double pct = job__optimize_reduction_pct(run);
    /* With collapse, before and after come from bvh_collapse_cost and bvh_cost_sah,
     * which agree to rounding: an unchanged tree must not read "0.00% higher". */
    char change[48];
    if (fabs(pct) < 1e-9) {
        (void)snprintf(change, sizeof change, "unchanged");
    } else {
        (void)snprintf(change, sizeof change, "%.2f%% %s", fabs(pct),
                       pct < 0.0 ? "higher" : "lower");
    }
    job__cli_print(io, "optimized:  SAH cost %.6f -> %.6f, %s (C_T = %g, C_I = %g, leaves: %s)\n",
                   run->sah_cost_before, run->sah_cost_after, change, spec->cost.ct, spec->cost.ci,
                   policy);
    job__cli_print(io, "stopped:    %s after %u batches in %.4f s, %llu of %llu moves kept",
                   job__optimize_stop_name(run), r->batches, r->seconds,
                   (unsigned long long)r->moves_kept, (unsigned long long)r->moves_tried);
    if (r->switched_to_random) {
        job__cli_print(io, ", random selection from batch %u", r->switch_batch + 1);
    }
    job__cli_print(io, "\n");
    if (r->parallel) {
        job__cli_print(io, "parallel:   %u thread%s, %llu searches done again after a conflict\n",
                       r->threads, r->threads == 1 ? "" : "s", (unsigned long long)r->moves_redone);
    }
}

static void print_limits(const job_cli_io *io, const optimize_options *o) {
    const bvh_optimize_config *c = &o->cfg;
    job__cli_print(io, "limits:    ");
    const char *sep = " ";
    if (c->converge_batches) {
        job__cli_print(io, "%sconverged after %u batches without a new best", sep,
                       c->converge_batches);
        sep = ", ";
    }
    if (c->time_limit > 0.0) {
        job__cli_print(io, "%stime %g s", sep, c->time_limit);
        sep = ", ";
    }
    if (c->max_batches) {
        job__cli_print(io, "%s%u batches", sep, c->max_batches);
        sep = ", ";
    }
    if (c->target_cost > 0.0) {
        job__cli_print(io, "%starget cost %g%s", sep, c->target_cost,
                       o->spec.collapse ? " (collapsed)" : "");
    }
    job__cli_print(io, "\n");
}

static void print_text(const job_cli_io *io, const optimize_options *o,
                       const job__build_result *res, const job__optimize_run *run) {
    const job__build_spec *spec = &o->spec;
    const bvh_optimize_config *c = &o->cfg;
    const bvh_stats *st = &res->stats;
    job__cli_print(io, "scene:      %s\n", spec->path);
    job__cli_print(io, "triangles:  %u (%u degenerate), %u vertices\n", mesh_n_triangles(res->mesh),
                   res->n_degenerate, mesh_n_vertices(res->mesh));
    const bvh_file_meta *file = o->start_path ? &o->start_meta : NULL;
    if (job__cli_tree_builder_binned(spec, file)) {
        job__cli_print(io, "builder:    binned, %u bins\n", spec->build.n_bins);
    } else {
        job__cli_print(io, "builder:    %s\n", job__cli_tree_builder_name(spec, file));
    }
    job__cli_print(io, "optimizer:  select %s, batch %g of the inner nodes, seed %llu, ",
                   bvh_select_measure_name(c->select), c->batch_fraction,
                   (unsigned long long)c->seed);
    if (c->random_after) {
        job__cli_print(io, "random after %u batches without a new best\n", c->random_after);
    } else {
        job__cli_print(io, "no switch to random\n");
    }
    print_limits(io, o);
    if (spec->collapse) {
        job__cli_print(io,
                       "leaves:     SAH collapse, max %u (optimized with 1 triangle each; the "
                       "tree with the best collapsed cost is kept)\n",
                       spec->max_leaf_size);
    } else {
        job__cli_print(io, "leaves:     1 triangle each\n");
    }
    job__cli_print_optimize_summary(io, spec, run);
    if (spec->collapse) {
        job__cli_print(io, "optimizer's own cost (1 triangle each): %.6f -> %.6f\n",
                       run->result.cost_before, run->result.cost_after);
    }
    job__cli_print(io, "tree:       %u nodes (%u inner, %u leaves), depth %u, largest leaf %u\n",
                   st->n_nodes, st->n_inner, st->n_leaves, st->depth, st->max_leaf_size);
    job__cli_print(io, "time:       import %.4f s, %s %.4f s, optimize %.4f s",
                   res->import_seconds, o->start_path ? "load" : "build",
                   o->start_path ? res->load_seconds : res->build_seconds, run->result.seconds);
    if (spec->collapse) {
        job__cli_print(io, ", collapse %.4f s", res->collapse_seconds);
    }
    job__cli_print(io, ", validate %.4f s\n", res->validate_seconds);
    if (o->trace_path) {
        job__cli_print(io, "trace:      %s (%u points)\n", o->trace_path,
                       bvh_trace_count(run->trace));
    }
}

/* The decimated trace for --json; NULL when out of memory. */
static json_t *trace_json(const job__optimize_run *run, bool with_collapsed) {
    bvh_trace_point *pts = malloc(sizeof *pts * JSON_TRACE_POINTS);
    json_t *arr = pts ? json_array() : NULL;
    uint32_t n = arr ? bvh_trace_decimate(run->trace, JSON_TRACE_POINTS, pts) : 0;
    for (uint32_t i = 0; i < n; ++i) {
        json_t *p = json_object();
        bool ok = p && job__json_put(p, "batch", json_integer(pts[i].batch));
        ok = ok && job__json_put(p, "seconds", json_real(pts[i].seconds));
        ok = ok && job__json_put(p, "cost", json_real(pts[i].cost));
        /* null where the collapsed cost was not sampled in that batch. */
        if (with_collapsed) {
            double c = pts[i].collapsed_cost;
            ok = ok && job__json_put(p, "collapsed_cost", isnan(c) ? json_null() : json_real(c));
        }
        ok = ok && job__json_put(p, "moved", json_integer(pts[i].nodes_moved));
        if (!ok) {
            json_decref(p);
        }
        if (!ok || json_array_append_new(arr, p) != 0) {
            json_decref(arr);
            arr = NULL;
            break;
        }
    }
    free(pts);
    return arr;
}

/* A limit that is off (0) is null. */
static json_t *limit_real(double v) {
    return v > 0.0 ? json_real(v) : json_null();
}

static bool put_settings(json_t *o, const optimize_options *opt, const job__build_result *res) {
    const job__build_spec *spec = &opt->spec;
    const bvh_optimize_config *c = &opt->cfg;
    json_t *file = json_string(spec->path); /* NULL for a path that is not UTF-8 */
    bool ok = job__json_put(o, "file", file ? file : json_null());
    ok = ok && job__json_put(o, "triangles", json_integer(mesh_n_triangles(res->mesh)));
    ok = ok && job__json_put(o, "vertices", json_integer(mesh_n_vertices(res->mesh)));
    ok = ok && job__json_put(o, "degenerate_triangles", json_integer(res->n_degenerate));
    const bvh_file_meta *from = opt->start_path ? &opt->start_meta : NULL;
    ok = ok && job__json_put(o, "builder", json_string(job__cli_tree_builder_name(spec, from)));
    if (job__cli_tree_builder_binned(spec, from)) {
        ok = ok && job__json_put(o, "bins", json_integer(spec->build.n_bins));
    }
    ok = ok && job__json_put(o, "select", json_string(bvh_select_measure_name(c->select)));
    ok = ok && job__json_put(o, "batch_fraction", json_real(c->batch_fraction));
    ok = ok && job__json_put(o, "seed", json_integer((json_int_t)c->seed));
    ok = ok && job__json_put(o, "converge_batches", json_integer(c->converge_batches));
    ok = ok && job__json_put(o, "random_after", json_integer(c->random_after));
    ok = ok && job__json_put(o, "time_limit", limit_real(c->time_limit));
    ok = ok && job__json_put(o, "max_batches",
                             c->max_batches ? json_integer(c->max_batches) : json_null());
    ok = ok && job__json_put(o, "target_cost", limit_real(c->target_cost));
    ok = ok && job__json_put(o, "ct", json_real(spec->cost.ct));
    ok = ok && job__json_put(o, "ci", json_real(spec->cost.ci));
    ok = ok && job__json_put(o, "leaf_policy",
                             json_string(spec->collapse ? "sah_collapse" : "one_per_leaf"));
    ok = ok && job__json_put(o, "max_leaf_size", json_integer(spec->max_leaf_size));
    return ok;
}

/* The --json report: one object, keys in a fixed order. NULL when out of memory. */
static json_t *report_json(const optimize_options *opt, const job__build_result *res,
                           const job__optimize_run *run) {
    const bvh_optimize_result *r = &run->result;
    const bvh_stats *st = &res->stats;
    json_t *o = json_object();
    bool ok = o && put_settings(o, opt, res);
    ok = ok && job__json_put(o, "sah_cost_before", json_real(run->sah_cost_before));
    ok = ok && job__json_put(o, "sah_cost_after", json_real(run->sah_cost_after));
    ok = ok && job__json_put(o, "reduction_pct", json_real(job__optimize_reduction_pct(run)));
    ok = ok && job__json_put(o, "opt_cost_before", json_real(r->cost_before));
    ok = ok && job__json_put(o, "opt_cost_after", json_real(r->cost_after));
    ok = ok && job__json_put(o, "import_seconds", json_real(res->import_seconds));
    ok = ok && job__json_put(o, "build_seconds", json_real(res->build_seconds));
    ok = ok && job__json_put(o, "load_seconds", json_real(res->load_seconds));
    ok = ok && job__json_put(o, "optimize_seconds", json_real(r->seconds));
    ok = ok && job__json_put(o, "optimize_wall_seconds", json_real(run->wall_seconds));
    ok = ok && job__json_put(o, "collapse_seconds", json_real(res->collapse_seconds));
    ok = ok && job__json_put(o, "validate_seconds", json_real(res->validate_seconds));
    ok = ok && job__json_put(o, "batches", json_integer(r->batches));
    ok = ok && job__json_put(o, "moves_tried", json_integer((json_int_t)r->moves_tried));
    ok = ok && job__json_put(o, "moves_kept", json_integer((json_int_t)r->moves_kept));
    ok = ok &&
         job__json_put(o, "optimizer_mode", json_string(r->parallel ? "parallel" : "sequential"));
    ok = ok && job__json_put(o, "threads", json_integer(r->threads));
    ok = ok && job__json_put(o, "moves_redone", json_integer((json_int_t)r->moves_redone));
    ok = ok && job__json_put(o, "stop_reason", json_string(job__optimize_stop_name(run)));
    ok = ok && job__json_put(o, "switched_to_random", json_boolean(r->switched_to_random));
    ok = ok && job__json_put(o, "switch_batch", json_integer(r->switch_batch));
    ok = ok && job__json_put(o, "nodes", json_integer(st->n_nodes));
    ok = ok && job__json_put(o, "inner_nodes", json_integer(st->n_inner));
    ok = ok && job__json_put(o, "leaves", json_integer(st->n_leaves));
    ok = ok && job__json_put(o, "largest_leaf", json_integer(st->max_leaf_size));
    ok = ok && job__json_put(o, "depth", json_integer(st->depth));
    ok = ok && job__json_put(o, "trace_points", json_integer(bvh_trace_count(run->trace)));
    ok = ok && job__json_put(o, "trace", trace_json(run, opt->spec.collapse));
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

static int print_json(const job_cli_io *io, const optimize_options *o, const job__build_result *res,
                      const job__optimize_run *run) {
    return job__cli_print_json(io, report_json(o, res, run));
}

/* import, build, optimize, collapse (when asked), measure, write the trace file. */
static bo_status run_pipeline(const optimize_options *o, job__build_result *res,
                              job__optimize_run *run, bo_error *err) {
    bo_status st = job__build_import(&o->spec, res, err);
    if (st == BO_OK) {
        st = o->start_path ? job__cli_tree_file_load(o->start_path, res, true, err)
                           : job__build_tree(&o->spec, res, err);
    }
    if (st == BO_OK) {
        st = job__optimize_tree(&o->spec, res, run, err);
    }
    if (st == BO_OK) {
        st = job__build_collapse(&o->spec, res, err);
    }
    if (st == BO_OK) {
        job__optimize_measure(&o->spec, res, run);
        if (o->trace_path) {
            st = job__trace_write_file(o->trace_path, run->trace, o->spec.collapse, err);
            if (st != BO_OK) {
                bo_error_prefix(err, "--trace: ");
            }
        }
    }
    if (st == BO_OK && o->tree_path) {
        st = job__cli_tree_file_save(o->tree_path, &o->spec, o->start_path ? &o->start_meta : NULL,
                                     res, true, err);
    }
    return st;
}

int job__cli_optimize(int argc, char **argv, const job_cli_io *io) {
    optimize_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_optimize_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    job__build_result res;
    job__build_result_init(&res);
    job__optimize_run run;
    job__optimize_run_init(&run);
    run.cfg = o.cfg;
    /* Ctrl-C stops the optimizer after its current batch (the callback says stop); the
     * best tree so far is reported as usual, with stop reason "interrupted", exit 130. */
    job__cli_progress line;
    job__cli_progress_start(&line, io->err);
    job__cli_optimize_progress op = {&line, CMD, &run};
    run.cfg.progress = job__cli_optimize_progress_fn;
    run.cfg.progress_user = &op;
    job__cli_interrupt_install();
    job__cli_progress_draw(&line, CMD ": reading %s and preparing the tree", o.spec.path);
    bo_error err;
    bo_error_clear(&err);
    bo_status st = run_pipeline(&o, &res, &run, &err);
    run.interrupted = job__cli_interrupted();
    job__cli_interrupt_restore();
    job__cli_progress_finish(&line);
    if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else if (o.json) {
        rc = print_json(io, &o, &res, &run);
    } else {
        print_text(io, &o, &res, &run);
        rc = JOB_CLI_EXIT_OK;
    }
    /* 130 only when the report says so: a Ctrl-C after the optimizer had stopped on its
     * own (during the collapse or the -o write) cut nothing short, and the report names
     * the real stop reason. */
    if (rc == JOB_CLI_EXIT_OK && strcmp(job__optimize_stop_name(&run), "interrupted") == 0) {
        rc = JOB__CLI_EXIT_INTERRUPTED;
    }
    job__optimize_run_release(&run);
    job__build_result_release(&res);
    return rc;
}

int job__cli_optimizer_option(int argc, char **argv, int *i, const job_cli_io *io,
                              bvh_optimize_config *cfg, const char **trace_path) {
    optimize_options o;
    memset(&o, 0, sizeof o);
    o.cfg = *cfg;
    o.trace_path = *trace_path;
    int rc = parse_optimizer_option(argc, argv, i, io, &o);
    if (rc == 0) {
        *cfg = o.cfg;
        *trace_path = o.trace_path;
    }
    return rc;
}
