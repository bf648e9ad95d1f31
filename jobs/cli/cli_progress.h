/* The progress line of the long bvhopt commands (optimize, render, batch): one line on
 * stderr, redrawn in place ("\r", then clear to the end of the line), at most about ten
 * times a second, and cleared before the command prints its result or its error. It is
 * drawn only when stderr is a terminal, so that scripts and tests see exactly the output
 * they saw before; BVHOPT_PROGRESS=1 forces it on (tests drive it through a pipe) and
 * BVHOPT_PROGRESS=0 off. Private to the jobs module. */
#ifndef JOBS_CLI_PROGRESS_H
#define JOBS_CLI_PROGRESS_H

#include "optimize_run.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* Redraws closer together than this are skipped (unless forced). */
#define JOB__CLI_PROGRESS_INTERVAL 0.1

typedef struct job__cli_progress {
    FILE *tty;        /* NULL: off, every call does nothing */
    double t_start;   /* job__build_now_seconds() at start: "elapsed" counts from here */
    double last_draw; /* when the line was last drawn; < 0: never */
    bool shown;       /* a line is on the screen (finish clears it) */
    unsigned columns; /* the terminal's width: a longer line is cut, since a wrapped one
                         cannot be redrawn in place */
} job__cli_progress;

/* Decides on or off (BVHOPT_PROGRESS, else isatty(err)) and starts the clock. */
void job__cli_progress_start(job__cli_progress *p, FILE *err);

/* True when the line is on and the last draw is at least JOB__CLI_PROGRESS_INTERVAL
 * ago: the caller then formats and draws. Cheap; call it as often as you like. */
bool job__cli_progress_due(const job__cli_progress *p);

/* Draws one line (printf format, no newline), cut to the terminal width. Drawn whether
 * due or not: throttle with job__cli_progress_due, or draw at once for a phase change. */
void job__cli_progress_draw(job__cli_progress *p, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Clears the line if one is shown, so that what follows starts on a clean line. */
void job__cli_progress_finish(job__cli_progress *p);

/* Seconds since start. */
double job__cli_progress_elapsed(const job__cli_progress *p);

/* A duration for the line: "8.2 s" below a minute, "3:07" (m:ss), "1:02:03" (h:mm:ss);
 * "?" when it is not known (negative, NaN or infinite). */
const char *job__cli_progress_time(double seconds, char *buf, size_t size);

/* Remaining time from the share done: elapsed * (1 - done) / done; -1 (unknown: "?")
 * while done is below 1% or not in (0, 1]. */
double job__cli_progress_eta(double elapsed, double done);

/* The optimizer's line, for bvh_optimize_config.progress (job__cli_optimize_progress_fn
 * with this as user): "LABEL: batch N, cost C (-R%), E elapsed, T left". R is against
 * the cost before the first batch (the trace's batch 0); T comes from the time limit
 * and/or the batch limit, else "?". Returns false (stop) once SIGINT arrived
 * (cli_interrupt.h). */
typedef struct job__cli_optimize_progress {
    job__cli_progress *line;
    const char *label;
    const job__optimize_run *run; /* its trace and cfg's limits; borrowed */
} job__cli_optimize_progress;

bool job__cli_optimize_progress_fn(void *user, uint32_t batch, double seconds, double cost);

#endif
