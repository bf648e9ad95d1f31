/* The optimizer's trace: cost against batches and seconds. */
#include "core/optimize.h"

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

uint32_t bvh_trace_decimate(const bvh_trace *trace, uint32_t max_points, bvh_trace_point *out) {
    uint32_t n = trace->n;
    if (n <= max_points) {
        memcpy(out, trace->points, sizeof *out * n);
        return n;
    }
    if (max_points < 2) {
        return 0;
    }
    /* Split [first, last] into max_points - 1 equal spans of cost drop (the cost only
     * falls), and keep the first point reaching each level: dense where the cost moves,
     * sparse on plateaus. Points are also kept at equal spans of batches so long flat
     * tails still show, half of the budget each. */
    const bvh_trace_point *p = trace->points;
    double c0 = p[0].best_cost, c1 = p[n - 1].best_cost;
    uint32_t half = (max_points - 2) / 2;
    uint32_t w = 0;
    out[w++] = p[0];
    uint32_t next_cost_level = 1, next_batch_level = 1;
    for (uint32_t i = 1; i + 1 < n && w + 1 < max_points; ++i) {
        bool keep = false;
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
        uint32_t n_batch_levels = max_points - 2 - half;
        if (n_batch_levels > 0 &&
            (uint64_t)i * (n_batch_levels + 1) >= (uint64_t)next_batch_level * (n - 1)) {
            keep = true;
            while ((uint64_t)i * (n_batch_levels + 1) >= (uint64_t)next_batch_level * (n - 1)) {
                ++next_batch_level;
            }
        }
        if (keep) {
            out[w++] = p[i];
        }
    }
    out[w++] = p[n - 1];
    return w;
}
