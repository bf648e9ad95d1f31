/* batch_eval: the verdicts of a regression batch against a baseline, and the batch's
 * JSON, Markdown and JUnit XML forms. Pure logic: no pipeline calls, no file I/O, no
 * printing. `bvhopt batch` fills a job_batch from its job_pipeline results; the daemon's
 * batches reuse the same rows, thresholds and verdicts.
 *
 * A batch is a list of rows, one per scene, in run order. A baseline is a batch read back
 * from the JSON a previous run wrote (job_batch_baseline_json, or job_batch_report_json,
 * whose extra members the reader skips). job_batch_evaluate gives each row a verdict:
 *   fail  the scene failed; it is in the baseline but not in the batch; its SAH cost
 *         (before or after optimizing) is worse than the baseline's by more than
 *         cost_fail_pct; its image comparison said FAIL; its mean error is above
 *         mean_error_fail
 *   warn  the cost is worse by more than cost_warn_pct; rendering is slower than the
 *         baseline by more than render_warn_pct and by more than render_warn_min_seconds
 *         (timing is noisy, so never a fail); the triangle count changed; the scene is
 *         new (not in the baseline)
 *   pass  anything else.
 * Every threshold is a strict "above": a cost exactly 1% worse is not a fail at 1%.
 * Each reason names the number, the baseline and the threshold:
 *   "sah_cost_after 160.2 is 3.1% above the baseline 155.4 (fail > 1%)".
 * The overall verdict is the worst row verdict (pass for an empty evaluation). */
#ifndef JOBS_BATCH_EVAL_H
#define JOBS_BATCH_EVAL_H

#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define JOB_BATCH_NAME_SIZE        256 /* scene name (file stem), NUL included */
#define JOB_BATCH_FAIL_REASON_SIZE 64
#define JOB_BATCH_ERROR_SIZE       512
#define JOB_BATCH_RAN_ON_SIZE      96
#define JOB_BATCH_REASON_SIZE      320
#define JOB_BATCH_MAX_REASONS      8
#define JOB_BATCH_FORMAT           "bvhopt-batch" /* the JSON's "format" member */
#define JOB_BATCH_FORMAT_VERSION   1

typedef struct job_batch_row {
    char name[JOB_BATCH_NAME_SIZE]; /* unique within a batch; UTF-8, no control chars */
    bool failed;                    /* the scene's pipeline failed ("status": "failed") */
    char fail_reason[JOB_BATCH_FAIL_REASON_SIZE]; /* job_pipeline's words, "" when ok */
    char error[JOB_BATCH_ERROR_SIZE];             /* the error message, "" when ok */
    uint32_t triangles;
    double sah_cost_before, sah_cost_after; /* in the spec's leaf policy */
    double render_seconds;
    bool compared;     /* a reference image was compared */
    bool pass;         /* the comparison's verdict (false when not compared) */
    double mean_error; /* of the comparison; 0 when not compared */
    double total_seconds;
    /* The daemon that ran it ("NODE/INSTANCE" of its claim); "" when run in-process. */
    char ran_on[JOB_BATCH_RAN_ON_SIZE];
} job_batch_row;

typedef struct job_batch {
    job_batch_row *rows;
    size_t n_rows, cap;
} job_batch;

/* Zeroes a batch (empty). */
void job_batch_init(job_batch *batch);
/* Frees the rows and zeroes the batch. NULL-safe. */
void job_batch_release(job_batch *batch);

/* Checks a scene name: 1..JOB_BATCH_NAME_SIZE-1 bytes of valid UTF-8 without control
 * characters. BO_ERR_INVALID_ARG saying what is wrong otherwise. */
bo_status job_batch_name_check(const char *name, bo_error *err);

/* Appends a copy of row. The name must pass job_batch_name_check and be new to the batch
 * (else BO_ERR_INVALID_ARG); numbers must be finite and >= 0. fail_reason and error are
 * copied with invalid UTF-8 and control characters replaced by '?'. BO_ERR_NOMEM. */
bo_status job_batch_add(job_batch *batch, const job_batch_row *row, bo_error *err);

/* The row called name, or NULL. Borrowed, valid until the next job_batch_add. */
const job_batch_row *job_batch_find(const job_batch *batch, const char *name);

typedef struct job_batch_thresholds {
    double cost_fail_pct;           /* 1: cost worse by more than 1% fails */
    double cost_warn_pct;           /* 0.2: ... by more than 0.2% warns (<= cost_fail_pct) */
    double mean_error_fail;         /* 1e-4: a compared image with a mean error above fails */
    bool comparison_fail;           /* true: the comparison's FAIL fails the row */
    double render_warn_pct;         /* 25: render_seconds slower by more than 25% warns */
    double render_warn_min_seconds; /* 0.05: ... and by more than 0.05 s (a noise floor) */
} job_batch_thresholds;

/* The defaults above. */
void job_batch_thresholds_defaults(job_batch_thresholds *th);
/* Every value finite and >= 0, cost_warn_pct <= cost_fail_pct; else BO_ERR_INVALID_ARG
 * naming the field. */
bo_status job_batch_thresholds_check(const job_batch_thresholds *th, bo_error *err);

typedef enum job_batch_verdict {
    JOB_BATCH_PASS = 0,
    JOB_BATCH_WARN = 1,
    JOB_BATCH_FAIL = 2,
} job_batch_verdict;

/* "pass", "warn", "fail". */
const char *job_batch_verdict_name(job_batch_verdict v);

typedef struct job_batch_reason {
    job_batch_verdict level; /* JOB_BATCH_WARN or JOB_BATCH_FAIL */
    char text[JOB_BATCH_REASON_SIZE];
} job_batch_reason;

typedef struct job_batch_row_eval {
    char name[JOB_BATCH_NAME_SIZE];
    bool in_batch;    /* current is set: the scene ran (ok or failed) */
    bool in_baseline; /* baseline is set */
    job_batch_row current;
    job_batch_row baseline;
    job_batch_verdict verdict; /* the worst reason level; pass without reasons */
    job_batch_reason reasons[JOB_BATCH_MAX_REASONS];
    size_t n_reasons;
} job_batch_row_eval;

typedef struct job_batch_eval {
    /* The batch's rows in batch order, then the baseline's rows missing from the batch, in
     * baseline order. */
    job_batch_row_eval *rows;
    size_t n_rows;
    size_t n_current; /* rows[0..n_current) are the batch's */
    bool has_baseline;
    job_batch_thresholds thresholds;
    size_t n_pass, n_warn, n_fail;
    job_batch_verdict overall; /* the worst of the rows */
    double total_seconds;      /* sum of the batch rows' total_seconds */
} job_batch_eval;

/* Evaluates batch against baseline (NULL: no baseline, so only the checks that need none:
 * failed scenes and image comparisons). th NULL means defaults. On success *out owns its
 * rows (copies; the inputs can go) and must be released; on failure *out is empty.
 * BO_ERR_INVALID_ARG for bad thresholds, BO_ERR_NOMEM. */
bo_status job_batch_evaluate(const job_batch *batch, const job_batch *baseline,
                             const job_batch_thresholds *th, job_batch_eval *out /* out */,
                             bo_error *err);
/* Frees what ev owns and zeroes it. NULL-safe. */
void job_batch_eval_release(job_batch_eval *ev);

/* The batch as a baseline: {"format": "bvhopt-batch", "version": 1, "scenes": [rows]}
 * with every row member, numbers written to round-trip exactly. *out is malloc'd text
 * ending in a newline (caller frees); NULL on failure (BO_ERR_NOMEM). */
bo_status job_batch_baseline_json(const job_batch *batch, char **out /* out */, bo_error *err);

/* The evaluation as JSON: the baseline form of the batch's rows, each with "verdict" and
 * "reasons" [{"level", "text"}], plus "missing" (baseline scenes not run, with their
 * verdict and reasons), "thresholds" and "summary" {scenes, pass, warn, fail, verdict,
 * baseline, total_seconds}. Readable as a baseline. */
bo_status job_batch_report_json(const job_batch_eval *ev, char **out /* out */, bo_error *err);

/* A Markdown summary: a headline with the overall verdict and counts, then one table
 * row per scene (verdict, triangles, costs, baseline cost, render seconds, mean error,
 * reasons). '|' and newlines in text are escaped so the table holds. */
bo_status job_batch_report_markdown(const job_batch_eval *ev, char **out /* out */, bo_error *err);

/* JUnit XML: one <testsuite name="bvhopt-batch">, one <testcase> per row; a fail row
 * carries <failure message="first fail reason"> with all reasons, a warn row its
 * reasons in <system-out>, and every testcase a "verdict" property. Text and attributes
 * are XML-escaped. */
bo_status job_batch_report_junit(const job_batch_eval *ev, char **out /* out */, bo_error *err);

/* Parses a baseline (either JSON form above) into *out (initialised here; on failure it
 * is empty). name is used in messages (NULL: "baseline"). Malformed JSON is BO_ERR_PARSE
 * with the line and column ("b.json:3:7: ..."); a wrong format, version, member type or
 * value is BO_ERR_INVALID_ARG naming the member ("b.json: scenes[1].sah_cost_after:
 * expected a number >= 0, got a string"). Unknown members are refused too (a typo in a
 * hand-edited baseline must not pass unseen). */
bo_status job_batch_baseline_parse(const char *text, size_t len, const char *name,
                                   job_batch *out /* out */, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
