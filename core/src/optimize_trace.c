/* The optimizer's trace: cost against batches and seconds. */
#include "core/optimize.h"
#include "optimize_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct bvh_trace {
    bvh_trace_point *points;
    uint32_t n, cap;
};

bo_status bvh_trace_create(bvh_trace **out, bo_error *err) {
    *out = calloc(1, sizeof **out);
    if (!*out) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot allocate a trace");
    }
    return BO_OK;
}

void bvh_trace_destroy(bvh_trace *trace) {
    if (trace) {
        free(trace->points);
        free(trace);
    }
}

uint32_t bvh_trace_count(const bvh_trace *trace) {
    return trace->n;
}

const bvh_trace_point *bvh_trace_points(const bvh_trace *trace) {
    return trace->points;
}

bo_status bvh_trace_append(bvh_trace *trace, const bvh_trace_point *p, bo_error *err) {
    if (trace->n == trace->cap) {
        uint32_t cap = trace->cap ? 2 * trace->cap : 256;
        bvh_trace_point *np = realloc(trace->points, sizeof *np * cap);
        if (!np) {
            return bo_error_set(err, BO_ERR_NOMEM, "cannot grow the trace to %u points", cap);
        }
        trace->points = np;
        trace->cap = cap;
    }
    trace->points[trace->n++] = *p;
    return BO_OK;
}

void bvh__trace_set_last_ray_cost(bvh_trace *trace, const double value[2]) {
    if (trace->n > 0) {
        trace->points[trace->n - 1].ray_cost_primary = value[0];
        trace->points[trace->n - 1].ray_cost_shadow = value[1];
    }
}

static bool is_checkpoint(const bvh_trace_point *p) {
    return !isnan(p->ray_cost_primary) || !isnan(p->ray_cost_shadow);
}

uint32_t bvh_trace_decimate(const bvh_trace *trace, uint32_t max_points, bvh_trace_point *out) {
    uint32_t n = trace->n;
    if (n <= max_points) {
        memcpy(out, trace->points, sizeof *out * n);
        return n;
    }
    if (max_points < 2) {
        return 0;
    }
    const bvh_trace_point *p = trace->points;
    /* Checkpoints carry what the cost alone does not show (the rays' cost), so they are
     * kept first: up to all but two of the budget, the earliest first. */
    uint32_t n_ckpt = 0;
    for (uint32_t i = 1; i + 1 < n; ++i) {
        n_ckpt += is_checkpoint(&p[i]) ? 1u : 0u;
    }
    uint32_t ckpt_budget = n_ckpt < max_points - 2 ? n_ckpt : max_points - 2;
    uint32_t budget = max_points - ckpt_budget; /* for the first, the last and the levels */
    /* Split [first, last] into budget - 1 equal spans of cost drop (the cost only
     * falls), and keep the first point reaching each level: dense where the cost moves,
     * sparse on plateaus. Points are also kept at equal spans of batches so long flat
     * tails still show, half of the budget each. */
    double c0 = p[0].best_cost, c1 = p[n - 1].best_cost;
    uint32_t half = (budget - 2) / 2;
    uint32_t n_batch_levels = budget - 2 - half;
    uint32_t w = 0, w_levels = 1, w_ckpt = 0;
    out[w++] = p[0];
    uint32_t next_cost_level = 1, next_batch_level = 1;
    for (uint32_t i = 1; i + 1 < n; ++i) {
        bool keep = false;
        if (w_levels + 1 < budget) {
            if (c0 > c1 && half > 0) {
                double level = c0 - (c0 - c1) * (double)next_cost_level / (double)(half + 1);
                if (p[i].best_cost <= level) {
                    keep = true;
                    while (next_cost_level <= half &&
                           p[i].best_cost <=
                               c0 - (c0 - c1) * (double)next_cost_level / (double)(half + 1)) {
                        ++next_cost_level;
                    }
                }
            }
            if (n_batch_levels > 0 &&
                (uint64_t)i * (n_batch_levels + 1) >= (uint64_t)next_batch_level * (n - 1)) {
                keep = true;
                while ((uint64_t)i * (n_batch_levels + 1) >= (uint64_t)next_batch_level * (n - 1)) {
                    ++next_batch_level;
                }
            }
            w_levels += keep ? 1u : 0u;
        }
        if (!keep && w_ckpt < ckpt_budget && is_checkpoint(&p[i])) {
            keep = true;
            ++w_ckpt;
        } else if (keep && is_checkpoint(&p[i]) && w_ckpt < ckpt_budget) {
            /* Kept by a level already: its checkpoint slot goes to a later one. */
            ++w_ckpt;
            --w_levels;
        }
        if (keep) {
            out[w++] = p[i];
        }
    }
    out[w++] = p[n - 1];
    return w;
}
