/* The optimize stage: bvh_optimize with the spec's costs and tracked collapse. */
#include "optimize_run.h"

#include <string.h>

void job__optimize_run_init(job__optimize_run *run) {
    memset(run, 0, sizeof *run);
    bvh_optimize_config_defaults(&run->cfg);
}

void job__optimize_run_release(job__optimize_run *run) {
    if (!run) {
        return;
    }
    bvh_trace_destroy(run->trace);
    memset(run, 0, sizeof *run);
}

bo_status job__optimize_tree(const job__build_spec *spec, job__build_result *res,
                             job__optimize_run *run, bo_error *err) {
    bvh_trace_destroy(run->trace);
    run->trace = NULL;
    bo_status st = bvh_trace_create(&run->trace, err);
    if (st != BO_OK) {
        return st;
    }
    /* A local copy, so that track_collapsed never points into a struct that moves. */
    bvh_optimize_config cfg = run->cfg;
    cfg.cost = spec->cost;
    bvh_collapse_config collapse;
    bvh_collapse_config_defaults(&collapse);
    collapse.max_leaf_size = spec->max_leaf_size;
    collapse.cost = spec->cost;
    cfg.track_collapsed = spec->collapse ? &collapse : NULL;
    double one_per_leaf_before = bvh_cost_sah(res->tree, &spec->cost);
    /* "Before" is measured the way "after" will be, by collapsing a copy of the tree
     * and costing it, so an unchanged tree reports exactly the same cost both times
     * (the optimizer's own collapsed-cost estimate sums in another order). */
    double collapsed_before = one_per_leaf_before;
    if (spec->collapse) {
        bvh_tree *copy = NULL;
        st = bvh_clone(res->tree, &copy, err);
        if (st == BO_OK) {
            st = bvh_collapse(copy, &collapse, err);
        }
        if (st == BO_OK) {
            collapsed_before = bvh_cost_sah(copy, &spec->cost);
        }
        bvh_destroy(copy);
        if (st != BO_OK) {
            bo_error_prefix(err, "%s: collapse before optimizing: ", spec->path);
            return st;
        }
    }
    double t0 = job__build_now_seconds();
    st = bvh_optimize(res->tree, &cfg, &run->result, run->trace, err);
    run->wall_seconds = job__build_now_seconds() - t0;
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: optimize: ", spec->path);
        return st;
    }
    run->sah_cost_before = spec->collapse ? collapsed_before : one_per_leaf_before;
    run->sah_cost_after = spec->collapse ? run->result.collapsed_after : run->result.cost_after;
    return job__build_validate(res, "optimization", err);
}

void job__optimize_measure(const job__build_spec *spec, job__build_result *res,
                           job__optimize_run *run) {
    job__build_measure(spec, res);
    run->sah_cost_after = res->sah_cost;
}

double job__optimize_reduction_pct(const job__optimize_run *run) {
    if (!(run->sah_cost_before > 0.0)) {
        return 0.0;
    }
    return 100.0 * (run->sah_cost_before - run->sah_cost_after) / run->sah_cost_before;
}

const char *job__optimize_stop_name(const job__optimize_run *run) {
    if (run->interrupted && run->result.stop_reason == BVH_STOP_CANCELLED) {
        return "interrupted";
    }
    return bvh_stop_reason_name(run->result.stop_reason);
}
