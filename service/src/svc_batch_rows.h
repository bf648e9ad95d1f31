/* svc_batch_rows: the rows of a daemon batch for batch_eval, read from each job's stored
 * state and report.json (the same numbers `bvhopt batch` takes from the pipeline). */
#ifndef SERVICE_SVC_BATCH_ROWS_H
#define SERVICE_SVC_BATCH_ROWS_H

#include "jobs/batch_eval.h"
#include "jobs/job_store.h"

#include <jansson.h>

/* The row of one finished job (rec terminal), named name. A succeeded job's numbers
 * come from its report.json; a failed or canceled one is a failed row with its reason
 * and recorded error. */
bo_status svc_batch_row_of_job(job_store *store, const job_record *rec, const char *name,
                               job_batch_row *row /* out */, bo_error *err);

/* Thresholds from an optional JSON object over the defaults; unknown members and bad
 * values are BO_ERR_INVALID_ARG naming them. */
bo_status svc_batch_thresholds_from_json(const json_t *obj, job_batch_thresholds *th /* out */,
                                         bo_error *err);

#endif
