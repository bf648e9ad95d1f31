/* The optimizer's full trace (every batch) as a file: CSV or a JSON array, chosen by the
 * file name, written safely (file_atomic.h). Private to the jobs module. */
#ifndef JOBS_TRACE_FILE_H
#define JOBS_TRACE_FILE_H

#include "core/optimize.h"
#include "core/status.h"

#include <stdbool.h>

typedef enum job__trace_format {
    JOB_TRACE_CSV,  /* NAME.csv */
    JOB_TRACE_JSON, /* NAME.json */
} job__trace_format;

/* The format a file name asks for; false unless it ends in ".csv" or ".json" (with
 * something before the dot). */
bool job__trace_format_from_path(const char *path, job__trace_format *out /* out */);

/* Writes every point of trace to path (format from its name), through PATH.tmp and a
 * rename.
 *   CSV: a header "batch,seconds,cost,best_cost,collapsed_cost,nodes_moved", then one
 *        line per point; collapsed_cost is empty unless with_collapsed.
 *   JSON: an array of objects with the same keys; collapsed_cost only with_collapsed.
 * Fails with BO_ERR_INVALID_ARG for another extension, BO_ERR_IO (path, operation and
 * errno's text in the message) or BO_ERR_NOMEM; path is then left as it was. */
bo_status job__trace_write_file(const char *path, const bvh_trace *trace, bool with_collapsed,
                                bo_error *err);

#endif
