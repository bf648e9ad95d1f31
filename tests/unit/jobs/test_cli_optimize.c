/* `bvhopt optimize` and the optimize step of `bvhopt main`, run as child processes on
 * the bundled bunny: the JSON report and its invariants, each stop rule, the collapsed
 * cost tracking, the --trace files (CSV and JSON), seeds, the text report, and bad
 * command lines (exit status, one "bvhopt: " line). */
#include "check.h"
#include "cli_run.h"

#define MAX_TRACE_LINES 100000

static const char *const stop_reasons[] = {"converged",   "target_cost", "time_limit",
                                           "batch_limit", "cancelled",   "nothing_to_do"};

static bool valid_stop_reason(const char *s) {
    for (size_t i = 0; s && i < sizeof stop_reasons / sizeof stop_reasons[0]; ++i) {
        if (strcmp(s, stop_reasons[i]) == 0) {
            return true;
        }
    }
    return false;
}

static bool get_bool(const json_t *j, const char *key) {
    const json_t *v = json_object_get(j, key);
    if (!json_is_boolean(v)) {
        fprintf(stderr, "%s:%d: key '%s' missing or not a boolean\n", __FILE__, __LINE__, key);
        ++bo_test_failures;
        return false;
    }
    return json_is_true(v);
}

/* sah_cost_* are in the reported leaf policy, and reduction_pct is computed from them.
 * With --collapse, before is the optimizer's collapsed-cost estimate (bvh_collapse_cost)
 * and after is bvh_cost_sah of the collapsed tree: two code paths that agree to
 * rounding, so an unchanged tree may come out an ulp "worse". */
static void check_costs(const json_t *j) {
    double before = get_num(j, "sah_cost_before"), after = get_num(j, "sah_cost_after");
    CHECK(isfinite(before));
    CHECK_DBL_GT(before, 0.0);
    CHECK_DBL_LE(after, before * (1 + 1e-12));
    CHECK_DBL_GT(after, 0.0);
    CHECK_NEAR(get_num(j, "reduction_pct"), 100.0 * (before - after) / before, 1e-12);
    double opt_before = get_num(j, "opt_cost_before"), opt_after = get_num(j, "opt_cost_after");
    CHECK_DBL_GT(opt_after, 0.0);
    CHECK_DBL_LE(opt_after, opt_before * (1 + 1e-12));
}

/* The keys of every optimize report, with what must hold for any run on the bunny. */
static void check_report(const json_t *j) {
    CHECK_CONTAINS(get_str(j, "file"), "bunny_npm.obj.gz");
    CHECK_EQ(get_int(j, "triangles"), BUNNY_TRIANGLES);
    CHECK(get_str(j, "builder") != NULL);
    CHECK(get_str(j, "select") != NULL);
    CHECK_DBL_GT(get_num(j, "batch_fraction"), 0.0);
    CHECK_GE(get_int(j, "seed"), 0);
    CHECK_DBL_GT(get_num(j, "ct"), 0.0);
    CHECK_DBL_GT(get_num(j, "ci"), 0.0);
    CHECK(get_str(j, "leaf_policy") != NULL);
    CHECK_GE(get_int(j, "max_leaf_size"), 1);
    check_costs(j);
    static const char *const seconds[] = {"import_seconds", "build_seconds", "optimize_seconds",
                                          "collapse_seconds"};
    for (size_t i = 0; i < sizeof seconds / sizeof seconds[0]; ++i) {
        double s = get_num(j, seconds[i]);
        CHECK_DBL_GE(s, 0.0);
        CHECK_DBL_LT(s, 60.0);
    }
    long long batches = get_int(j, "batches");
    CHECK_GE(batches, 0);
    CHECK_LE(get_int(j, "moves_kept"), get_int(j, "moves_tried"));
    CHECK(valid_stop_reason(get_str(j, "stop_reason")));
    if (get_bool(j, "switched_to_random")) {
        CHECK_LE(get_int(j, "switch_batch"), batches);
    } else {
        CHECK_EQ(get_int(j, "switch_batch"), 0);
    }
    long long nodes = get_int(j, "nodes"), leaves = get_int(j, "leaves");
    CHECK_EQ(nodes, 2 * leaves - 1);
    CHECK_GE(get_int(j, "depth"), 12); /* ceil(log2(3674)) for any binary tree */
    CHECK_EQ(get_int(j, "trace_points"), batches + 1);
    /* The decimated trace: batch 0 first, the last batch last, in order, <= 300. */
    const json_t *trace = json_object_get(j, "trace");
    CHECK(json_is_array(trace));
    size_t n = json_array_size(trace);
    CHECK_GE(n, 1);
    CHECK_LE(n, 300);
    CHECK_LE(n, (size_t)batches + 1);
    bool collapsed = strcmp(get_str(j, "leaf_policy"), "sah_collapse") == 0;
    long long prev_batch = -1;
    for (size_t i = 0; i < n; ++i) {
        const json_t *p = json_array_get(trace, i);
        long long b = get_int(p, "batch");
        CHECK_GT(b, prev_batch);
        prev_batch = b;
        CHECK_DBL_GE(get_num(p, "seconds"), 0.0);
        CHECK_DBL_GT(get_num(p, "cost"), 0.0);
        CHECK_GE(get_int(p, "moved"), 0);
        CHECK_EQ(json_object_get(p, "collapsed_cost") != NULL, collapsed);
    }
    if (n > 0) {
        CHECK_EQ(get_int(json_array_get(trace, 0), "batch"), 0);
        CHECK_EQ(prev_batch, batches);
        CHECK_NEAR(get_num(json_array_get(trace, 0), "cost"), get_num(j, "opt_cost_before"), 1e-12);
    }
}

/* `build FILE --json [--collapse]`: the cost of the freshly built tree. */
static double built_cost(bool collapse) {
    const char *plain[] = {"build", bunny, "--json", NULL};
    const char *coll[] = {"build", bunny, "--collapse", "--json", NULL};
    json_t *j = run_json(collapse ? coll : plain);
    double c = j ? get_num(j, "sah_cost") : (double)NAN;
    json_decref(j);
    return c;
}

static void test_optimize_json_defaults(void) {
    const char *args[] = {"optimize", bunny, "--json", NULL};
    json_t *j = run_json(args);
    if (!j) {
        return;
    }
    check_report(j);
    /* The defaults are bvh_optimize_config_defaults and the sweep builder. */
    CHECK_STR_EQ(get_str(j, "builder"), "sweep");
    CHECK_STR_EQ(get_str(j, "select"), "combined");
    CHECK_DBL_EQ(get_num(j, "batch_fraction"), 0.01);
    CHECK_EQ(get_int(j, "seed"), 1);
    CHECK_EQ(get_int(j, "converge_batches"), 20);
    CHECK_EQ(get_int(j, "random_after"), 5);
    CHECK(json_is_null(json_object_get(j, "time_limit")));
    CHECK(json_is_null(json_object_get(j, "max_batches")));
    CHECK(json_is_null(json_object_get(j, "target_cost")));
    CHECK_DBL_EQ(get_num(j, "ct"), 3.0);
    CHECK_DBL_EQ(get_num(j, "ci"), 2.0);
    CHECK_STR_EQ(get_str(j, "leaf_policy"), "one_per_leaf");
    CHECK_EQ(get_int(j, "max_leaf_size"), 1);
    CHECK_EQ(get_int(j, "nodes"), 2 * BUNNY_TRIANGLES - 1);
    CHECK_DBL_EQ(get_num(j, "collapse_seconds"), 0.0);
    /* Without --collapse the reported costs are the optimizer's own. */
    CHECK_NEAR(get_num(j, "sah_cost_before"), built_cost(false), 1e-12);
    CHECK_NEAR(get_num(j, "sah_cost_before"), get_num(j, "opt_cost_before"), 1e-12);
    CHECK_NEAR(get_num(j, "sah_cost_after"), get_num(j, "opt_cost_after"), 1e-12);
    /* The bunny has room to improve, and the default run stops by convergence. */
    CHECK_DBL_LT(get_num(j, "sah_cost_after"), get_num(j, "sah_cost_before"));
    CHECK_DBL_GT(get_num(j, "reduction_pct"), 0.5);
    CHECK_GT(get_int(j, "batches"), 20);
    CHECK_GT(get_int(j, "moves_kept"), 0);
    CHECK_STR_EQ(get_str(j, "stop_reason"), "converged");
    CHECK_STR_EQ(get_str(j, "optimizer_mode"), "sequential");
    CHECK_EQ(get_int(j, "threads"), 1);
    CHECK_EQ(get_int(j, "moves_redone"), 0);
    json_decref(j);
}

/* --parallel and --threads N: the batch-parallel optimizer, reported as such, the same
 * tree for 1 and 2 threads (and a collapsed cost that never rises). */
static void test_optimize_parallel(void) {
    const char *one[] = {"optimize", bunny, "--collapse", "--parallel", "--json", NULL};
    const char *two[] = {"optimize", bunny, "--collapse", "--threads", "2", "--json", NULL};
    json_t *a = run_json(one);
    json_t *b = run_json(two);
    if (!a || !b) {
        json_decref(a);
        json_decref(b);
        return;
    }
    check_report(a);
    check_report(b);
    CHECK_STR_EQ(get_str(a, "optimizer_mode"), "parallel");
    CHECK_STR_EQ(get_str(b, "optimizer_mode"), "parallel");
    CHECK_EQ(get_int(a, "threads"), 1);
    CHECK_EQ(get_int(b, "threads"), 2);
    CHECK_DBL_EQ(get_num(a, "sah_cost_after"), get_num(b, "sah_cost_after"));
    CHECK_DBL_EQ(get_num(a, "opt_cost_after"), get_num(b, "opt_cost_after"));
    CHECK_EQ(get_int(a, "batches"), get_int(b, "batches"));
    CHECK_EQ(get_int(a, "moves_kept"), get_int(b, "moves_kept"));
    CHECK_EQ(get_int(a, "moves_redone"), get_int(b, "moves_redone"));
    CHECK_DBL_LE(get_num(a, "sah_cost_after"), get_num(a, "sah_cost_before"));
    json_decref(a);
    json_decref(b);
}

static void test_optimize_json_collapse(void) {
    char trace_path[600];
    snprintf(trace_path, sizeof trace_path, "%s/collapse.json", tmp_dir);
    const char *args[] = {"optimize", bunny, "--collapse", "--trace", trace_path, "--json", NULL};
    json_t *j = run_json(args);
    if (!j) {
        return;
    }
    check_report(j);
    CHECK_STR_EQ(get_str(j, "leaf_policy"), "sah_collapse");
    CHECK_EQ(get_int(j, "max_leaf_size"), 8);
    CHECK_LE(get_int(j, "largest_leaf"), 8);
    CHECK_GT(get_int(j, "largest_leaf"), 1);
    CHECK_LT(get_int(j, "nodes"), 2 * BUNNY_TRIANGLES - 1);
    /* before = the freshly built tree, collapsed (what `build --collapse` reports). */
    CHECK_NEAR(get_num(j, "sah_cost_before"), built_cost(true), 1e-12);
    CHECK_NEAR(get_num(j, "opt_cost_before"), built_cost(false), 1e-12);
    /* Collapsing merges only where that is cheaper. */
    CHECK_DBL_LT(get_num(j, "sah_cost_after"), get_num(j, "opt_cost_after"));
    CHECK_DBL_LT(get_num(j, "sah_cost_after"), get_num(j, "sah_cost_before"));
    CHECK_DBL_GT(get_num(j, "reduction_pct"), 0.5);
    /* The tree kept is the one with the lowest collapsed cost of the whole run. */
    json_error_t jerr;
    json_t *full = json_load_file(trace_path, 0, &jerr);
    CHECK(json_is_array(full));
    CHECK_EQ(json_array_size(full), get_int(j, "batches") + 1);
    double best = (double)INFINITY;
    size_t sampled = 0;
    for (size_t i = 0; i < json_array_size(full); ++i) {
        json_t *c = json_object_get(json_array_get(full, i), "collapsed_cost");
        CHECK(c != NULL); /* present: a number where sampled, null where not */
        if (json_is_number(c)) {
            best = json_number_value(c) < best ? json_number_value(c) : best;
            ++sampled;
        }
    }
    CHECK_GE(sampled, 8); /* the first batches are always sampled */
    CHECK_NEAR(get_num(j, "sah_cost_after"), best, 1e-9);
    json_decref(full);
    json_decref(j);
    CHECK_EQ(remove(trace_path), 0);
}

static void test_optimize_batch_limit(void) {
    const char *args[] = {"optimize", bunny, "--max-batches", "3", "--json", NULL};
    json_t *j = run_json(args);
    if (j) {
        check_report(j);
        CHECK_EQ(get_int(j, "max_batches"), 3);
        CHECK_EQ(get_int(j, "batches"), 3);
        CHECK_STR_EQ(get_str(j, "stop_reason"), "batch_limit");
        CHECK_EQ(json_array_size(json_object_get(j, "trace")), 4);
    }
    json_decref(j);
}

static void test_optimize_target_cost(void) {
    double plain = built_cost(false), collapsed = built_cost(true);
    char above[64], below[64], between[64];
    snprintf(above, sizeof above, "%.17g", plain * 1.01);
    snprintf(below, sizeof below, "%.17g", plain * 0.995);
    /* Between the built tree's collapsed cost and its one-per-leaf cost. */
    CHECK_DBL_LT(collapsed * 1.01, plain);
    snprintf(between, sizeof between, "%.17g", collapsed * 1.01);

    const char *reached[] = {"optimize", bunny, "--target-cost", above, "--json", NULL};
    json_t *j = run_json(reached);
    if (j) {
        check_report(j);
        CHECK_EQ(get_int(j, "batches"), 0);
        CHECK_STR_EQ(get_str(j, "stop_reason"), "target_cost");
        CHECK_DBL_EQ(get_num(j, "sah_cost_after"), get_num(j, "sah_cost_before"));
        CHECK_NEAR(get_num(j, "target_cost"), plain * 1.01, 1e-15);
    }
    json_decref(j);

    const char *reachable[] = {"optimize", bunny, "--target-cost", below, "--json", NULL};
    j = run_json(reachable);
    if (j) {
        check_report(j);
        CHECK_GT(get_int(j, "batches"), 0);
        CHECK_STR_EQ(get_str(j, "stop_reason"), "target_cost");
        CHECK_DBL_LE(get_num(j, "sah_cost_after"), plain * 0.995 * (1 + 1e-12));
    }
    json_decref(j);

    /* With --collapse the target is compared with the collapsed cost: `between` is above
     * it (stop at once) although the one-per-leaf cost is far above `between`. */
    const char *coll[] = {"optimize", bunny,    "--collapse", "--target-cost",
                          between,    "--json", NULL};
    j = run_json(coll);
    if (j) {
        check_report(j);
        CHECK_EQ(get_int(j, "batches"), 0);
        CHECK_STR_EQ(get_str(j, "stop_reason"), "target_cost");
        CHECK_NEAR(get_num(j, "sah_cost_after"), get_num(j, "sah_cost_before"), 1e-12);
        CHECK_NEAR(get_num(j, "sah_cost_before"), collapsed, 1e-12);
    }
    json_decref(j);
    /* Without --collapse the same number is below reach of a few batches. */
    const char *plain_args[] = {"optimize",      bunny, "--target-cost", between,
                                "--max-batches", "5",   "--json",        NULL};
    j = run_json(plain_args);
    if (j) {
        CHECK_EQ(get_int(j, "batches"), 5);
        CHECK_STR_EQ(get_str(j, "stop_reason"), "batch_limit");
    }
    json_decref(j);
}

static void test_optimize_time_limit(void) {
    const char *args[] = {"optimize",     bunny, "--converge", "0",
                          "--time-limit", "0.2", "--json",     NULL};
    json_t *j = run_json(args);
    if (j) {
        check_report(j);
        CHECK_STR_EQ(get_str(j, "stop_reason"), "time_limit");
        CHECK_DBL_EQ(get_num(j, "time_limit"), 0.2);
        double s = get_num(j, "optimize_seconds");
        CHECK_DBL_GE(s, 0.2);
        CHECK_DBL_LT(s, 5.0);
    }
    json_decref(j);
}

/* Splits a CSV line in place into at most max fields. */
static int split_csv(char *line, char **fields, int max) {
    int n = 0;
    fields[n++] = line;
    for (char *p = line; *p && n < max; ++p) {
        if (*p == ',') {
            *p = '\0';
            fields[n++] = p + 1;
        }
    }
    return n;
}

static double field_num(const char *s) {
    char *end = NULL;
    double v = strtod(s, &end);
    if (!*s || *end != '\0') {
        fprintf(stderr, "%s:%d: '%s' is not a number\n", __FILE__, __LINE__, s);
        ++bo_test_failures;
        return (double)NAN;
    }
    return v;
}

/* Checks a trace CSV against its run's report: one line per batch (and batch 0),
 * costs that never rise, the last one the report's. */
static void check_trace_csv(const char *path, const json_t *report, bool collapsed) {
    char *text = slurp(path);
    if (!text) {
        ++bo_test_failures;
        return;
    }
    const char *header = "batch,seconds,cost,best_cost,collapsed_cost,nodes_moved\n";
    CHECK_EQ(strncmp(text, header, strlen(header)), 0);
    long long batches = get_int(report, "batches");
    CHECK_EQ(count_lines(text), batches + 2); /* header + batch 0 + one per batch */
    char *line = strchr(text, '\n');
    long long row = 0;
    double prev_cost = (double)INFINITY, prev_best = (double)INFINITY, last_cost = (double)NAN;
    while (line && line[1] && row < MAX_TRACE_LINES) {
        char *start = line + 1;
        line = strchr(start, '\n');
        if (line) {
            *line = '\0';
        }
        char *f[7];
        int nf = split_csv(start, f, 7);
        CHECK_EQ(nf, 6);
        if (nf != 6) {
            break;
        }
        CHECK_DBL_EQ(field_num(f[0]), (double)row);
        CHECK_DBL_GE(field_num(f[1]), 0.0);
        double cost = field_num(f[2]), best = field_num(f[3]);
        /* Moves that would raise the cost are undone. The optimizer re-sums its
         * incremental area sum every 16 batches, which may move the cost by an ulp. */
        CHECK_DBL_LE(cost, prev_cost * (1 + 1e-12));
        CHECK_DBL_LE(best, prev_best);
        CHECK_DBL_LE(best, cost);
        if (collapsed) {
            /* Sampled for the first batches, then as often as stays cheap: a positive
             * number or empty. */
            if (row < 8 || *f[4]) {
                CHECK_DBL_GT(field_num(f[4]), 0.0);
            }
        } else {
            CHECK_STR_EQ(f[4], "");
        }
        CHECK_GE(field_num(f[5]), 0.0);
        prev_cost = cost;
        prev_best = best;
        last_cost = cost;
        ++row;
    }
    CHECK_EQ(row, batches + 1);
    if (!collapsed) { /* with collapse, the tree kept may be an earlier one */
        CHECK_NEAR(last_cost, get_num(report, "opt_cost_after"), 1e-9);
    }
    free(text);
}

static void test_optimize_trace_csv(void) {
    char path[600], tmp[620];
    snprintf(path, sizeof path, "%s/trace.csv", tmp_dir);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    /* An old file in the way is replaced whole. */
    write_tmp("trace.csv", "old content\n", path, sizeof path);
    const char *args[] = {"optimize", bunny, "--trace", path, "--json", NULL};
    json_t *j = run_json(args);
    if (j) {
        CHECK_GT(get_int(j, "batches"), 16); /* past a re-sum of the area sum */
        check_trace_csv(path, j, false);
    }
    json_decref(j);
    FILE *left = fopen(tmp, "rb");
    CHECK(left == NULL); /* the temp file was renamed */
    if (left) {
        fclose(left);
        remove(tmp);
    }

    const char *coll[] = {"optimize", bunny,    "--collapse", "--max-batches", "20", "--trace",
                          path,       "--json", NULL};
    j = run_json(coll);
    if (j) {
        CHECK_EQ(get_int(j, "batches"), 20);
        check_trace_csv(path, j, true);
    }
    json_decref(j);

    /* The text report names the trace file. */
    const char *text_args[] = {"optimize", bunny, "--max-batches", "2", "--trace", path, NULL};
    run_result r = run_bvhopt(text_args);
    CHECK_EQ(r.status, 0);
    CHECK_CONTAINS(r.out, "trace.csv (3 points)");
    run_free(&r);
    CHECK_EQ(remove(path), 0);
}

static void test_optimize_seed_repeatable(void) {
    const char *args[] = {"optimize", bunny, "--seed", "7", "--collapse", "--json", NULL};
    json_t *a = run_json(args);
    json_t *b = run_json(args);
    if (a && b) {
        CHECK_EQ(get_int(a, "seed"), 7);
        CHECK_DBL_EQ(get_num(a, "sah_cost_after"), get_num(b, "sah_cost_after"));
        CHECK_DBL_EQ(get_num(a, "opt_cost_after"), get_num(b, "opt_cost_after"));
        CHECK_EQ(get_int(a, "batches"), get_int(b, "batches"));
        CHECK_EQ(get_int(a, "moves_tried"), get_int(b, "moves_tried"));
        CHECK_EQ(get_int(a, "moves_kept"), get_int(b, "moves_kept"));
    }
    json_decref(b);
    json_decref(a);
}

static void test_optimize_random_seeds_differ(void) {
    const char *one[] = {"optimize", bunny, "--select", "random", "--seed", "1", "--json", NULL};
    const char *two[] = {"optimize", bunny, "--select", "random", "--seed", "2", "--json", NULL};
    json_t *a = run_json(one);
    json_t *b = run_json(two);
    if (a && b) {
        check_report(a);
        check_report(b);
        CHECK_STR_EQ(get_str(a, "select"), "random");
        CHECK(!get_bool(a, "switched_to_random")); /* it is random from the start */
        bool differ = get_num(a, "opt_cost_after") != get_num(b, "opt_cost_after") ||
                      get_int(a, "moves_tried") != get_int(b, "moves_tried") ||
                      get_int(a, "moves_kept") != get_int(b, "moves_kept");
        CHECK(differ);
    }
    json_decref(b);
    json_decref(a);
}

static void test_optimize_options_applied(void) {
    const char *args[] = {"optimize",   bunny,      "--builder",      "binned",  "--bins",
                          "8",          "--select", "area",           "--batch", "0.05",
                          "--converge", "3",        "--random-after", "0",       "--ct",
                          "1.5",        "--ci=1",   "--json",         NULL};
    json_t *j = run_json(args);
    if (j) {
        check_report(j);
        CHECK_STR_EQ(get_str(j, "builder"), "binned");
        CHECK_EQ(get_int(j, "bins"), 8);
        CHECK_STR_EQ(get_str(j, "select"), "area");
        CHECK_DBL_EQ(get_num(j, "batch_fraction"), 0.05);
        CHECK_EQ(get_int(j, "converge_batches"), 3);
        CHECK_EQ(get_int(j, "random_after"), 0);
        CHECK(!get_bool(j, "switched_to_random"));
        CHECK_DBL_EQ(get_num(j, "ct"), 1.5);
        CHECK_DBL_EQ(get_num(j, "ci"), 1.0);
        CHECK_STR_EQ(get_str(j, "stop_reason"), "converged");
    }
    json_decref(j);
}

static void test_optimize_text_report(void) {
    const char *args[] = {"optimize", bunny, "--collapse", "--max-leaf", "6", "--ct", "2.5", NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    CHECK_CONTAINS(r.out, "3674 (0 degenerate)");
    CHECK_CONTAINS(r.out, "select combined, batch 0.01");
    CHECK_CONTAINS(r.out, "leaves:     SAH collapse, max 6");
    CHECK_CONTAINS(r.out, "optimized:  SAH cost ");
    CHECK_CONTAINS(r.out, "% lower (C_T = 2.5, C_I = 2, leaves: SAH collapse, max 6)");
    CHECK_CONTAINS(r.out, "stopped:    converged after ");
    CHECK_CONTAINS(r.out, ", optimize ");
    CHECK_CONTAINS(r.out, ", collapse ");
    run_free(&r);
}

static void test_optimize_help(void) {
    /* The options are explained in the command's own help; the overview lists synopses. */
    const char *args[] = {"optimize", "--help", NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_CONTAINS(r.out, "bvhopt optimize FILE [--builder median|sweep|binned]");
    CHECK_CONTAINS(r.out, "[--trace FILE.csv|FILE.json] [--parallel] [--threads N]");
    CHECK_CONTAINS(r.out,
                   "the tree with\n                   the best collapsed cost is the one kept");
    CHECK_CONTAINS(r.out, "--threads N      threads for it, 1..64");
    CHECK_CONTAINS(r.out, "--parallel --threads 1 and --threads 2 give\n");
    run_free(&r);
    const char *sub[] = {"help", "optimize", NULL};
    r = run_bvhopt(sub);
    CHECK_EQ(r.status, 0);
    CHECK_CONTAINS(r.out, "usage: bvhopt optimize FILE");
    CHECK_CONTAINS(r.out, "[--parallel] [--threads N]");
    run_free(&r);
}

static void test_optimize_usage_errors(void) {
    enum { U = 2 };
    static const struct {
        const char *option, *value, *needle;
    } bad[] = {
        {"--select", "best", "unknown --select 'best'"},
        {"--batch", "0", "--batch must be a number in (0, 1]"},
        {"--batch", "1.5", "--batch must be a number in (0, 1]"},
        {"--batch", "-0.5", "--batch must be a number in (0, 1]"},
        {"--batch", "nan", "--batch must be a number in (0, 1]"},
        {"--time-limit", "-1", "--time-limit must be a number of seconds >= 0"},
        {"--time-limit", "soon", "--time-limit must be a number of seconds >= 0"},
        {"--max-batches", "-3", "--max-batches must be an integer"},
        {"--target-cost", "0", "--target-cost must be a positive number"},
        {"--converge", "x", "--converge must be an integer"},
        {"--random-after", "1.5", "--random-after must be an integer"},
        {"--seed", "-1", "--seed must be an integer"},
        {"--seed", "99999999999999999999", "--seed must be an integer"},
        {"--trace", "out.txt", "--trace FILE must end in .csv or .json, got 'out.txt'"},
        {"--trace", "out.csv.gz", "--trace FILE must end in .csv or .json"},
        {"--builder", "octree", "unknown builder 'octree'"},
        {"--ct", "-2", "--ct must be a positive number"},
        {"--threads", "0", "--threads must be an integer in 1..64, got '0'"},
        {"--threads", "65", "--threads must be an integer in 1..64"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        const char *args[] = {"optimize", bunny, bad[i].option, bad[i].value, "--json", NULL};
        expect_failure(args, U, bad[i].needle);
    }
    const char *no_value[] = {"optimize", bunny, "--select", NULL};
    expect_failure(no_value, U, "--select needs a value");
    const char *no_file[] = {"optimize", "--json", NULL};
    expect_failure(no_file, U, "optimize: missing FILE");
    const char *two_files[] = {"optimize", bunny, bunny, NULL};
    expect_failure(two_files, U, "more than one FILE");
    const char *unknown[] = {"optimize", bunny, "--fast", NULL};
    expect_failure(unknown, U, "unknown option '--fast'");
    const char *leaf[] = {"optimize", bunny, "--max-leaf", "4", NULL};
    expect_failure(leaf, U, "--max-leaf applies only with --collapse");
    const char *forever[] = {"optimize", bunny, "--converge", "0", NULL};
    expect_failure(forever, U, "--converge 0 needs --time-limit or --max-batches");
}

static void test_optimize_input_errors(void) {
    enum { I = 1 };
    char missing[600], trace[600];
    snprintf(missing, sizeof missing, "%s/no_such_scene.obj", tmp_dir);
    const char *miss[] = {"optimize", missing, "--json", NULL};
    expect_failure(miss, I, missing);
    /* The trace goes into a folder that does not exist: nothing on stdout, exit 1. */
    snprintf(trace, sizeof trace, "%s/no_such_dir/trace.csv", tmp_dir);
    const char *bad_trace[] = {"optimize", bunny, "--max-batches", "1",
                               "--trace",  trace, "--json",        NULL};
    expect_failure(bad_trace, I, "no_such_dir/trace.csv.tmp");
    expect_failure(bad_trace, I, strerror(ENOENT));
}

/* The main job's report: the optimizer's stop reason, and costs that agree with the
 * printed summary and with `build --collapse` on the same mesh. */
static void test_main_reports_optimizer(void) {
    char out[700], report[800];
    snprintf(out, sizeof out, "%s/main_report", tmp_dir);
    snprintf(report, sizeof report, "%s/report.json", out);
    const char *args[] = {"main", "--out", out, "--reference", "none", NULL};
    run_result r = run_bvhopt(args);
    CHECK_EQ(r.status, 0);
    CHECK_STR_EQ(r.err, "");
    json_t *j = json_load_file(report, 0, NULL);
    CHECK(j != NULL);
    json_t *opt = json_object_get(j, "optimizer");
    json_t *bvh = json_object_get(j, "bvh");
    CHECK(json_is_object(opt) && json_is_object(bvh));
    CHECK(valid_stop_reason(json_string_value(json_object_get(opt, "stop_reason"))));
    CHECK_STR_EQ(json_string_value(json_object_get(bvh, "builder")), "sweep");
    CHECK_STR_EQ(json_string_value(json_object_get(bvh, "leaf_policy")), "SAH collapse, max 8");
    double before = json_number_value(json_object_get(json_object_get(bvh, "before"), "sah_cost"));
    double after = json_number_value(json_object_get(json_object_get(bvh, "after"), "sah_cost"));
    double pct = json_number_value(json_object_get(bvh, "reduction_pct"));
    CHECK_DBL_LT(after, before);
    CHECK_NEAR(pct, 100.0 * (before - after) / before, 1e-9);
    /* before is the built tree, collapsed: what `build --collapse` reports. */
    CHECK_NEAR(before, built_cost(true), 1e-6);
    /* The optimizer's own after cost is the final collapsed tree's. */
    CHECK_NEAR(json_number_value(json_object_get(opt, "sah_cost_after")), after, 1e-9);
    CHECK(json_array_size(json_object_get(opt, "series")) >= 2);
    char line[200];
    snprintf(line, sizeof line, "SAH collapse, max 8): %.4f before, %.4f after", before, after);
    CHECK_CONTAINS(r.out, line);
    json_decref(j);
    run_free(&r);
    remove_flat_dir(out);
}

int main(int argc, char **argv) {
    if (!cli_run_setup()) {
        return 1;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_optimize_json_defaults),
        BO_TEST(test_optimize_parallel),
        BO_TEST(test_optimize_json_collapse),
        BO_TEST(test_optimize_batch_limit),
        BO_TEST(test_optimize_target_cost),
        BO_TEST(test_optimize_time_limit),
        BO_TEST(test_optimize_trace_csv),
        BO_TEST(test_optimize_seed_repeatable),
        BO_TEST(test_optimize_random_seeds_differ),
        BO_TEST(test_optimize_options_applied),
        BO_TEST(test_optimize_text_report),
        BO_TEST(test_optimize_help),
        BO_TEST(test_optimize_usage_errors),
        BO_TEST(test_optimize_input_errors),
        BO_TEST(test_main_reports_optimizer),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    cli_run_teardown();
    return rc || bo_test_failures ? 1 : 0;
}
