/* The progress line on stderr (cli_progress.h). */
#include "cli_progress.h"

#include "build_run.h"
#include "cli_interrupt.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#define DEFAULT_COLUMNS 80u
#define LINE_MAX_BYTES  512

static bool wanted(FILE *err) {
    const char *force = getenv("BVHOPT_PROGRESS");
    if (force != NULL && strcmp(force, "1") == 0) {
        return true;
    }
    if (force != NULL && strcmp(force, "0") == 0) {
        return false;
    }
    int fd = fileno(err);
    return fd >= 0 && isatty(fd);
}

static unsigned terminal_columns(FILE *err) {
    struct winsize ws;
    memset(&ws, 0, sizeof ws);
    int fd = fileno(err);
    if (fd >= 0 && ioctl(fd, TIOCGWINSZ, &ws) == 0 && ws.ws_col >= 20) {
        return ws.ws_col;
    }
    return DEFAULT_COLUMNS;
}

void job__cli_progress_start(job__cli_progress *p, FILE *err) {
    memset(p, 0, sizeof *p);
    p->tty = err != NULL && wanted(err) ? err : NULL;
    p->t_start = job__build_now_seconds();
    p->last_draw = -1.0;
    p->columns = p->tty ? terminal_columns(err) : DEFAULT_COLUMNS;
}

bool job__cli_progress_due(const job__cli_progress *p) {
    if (p == NULL || p->tty == NULL) {
        return false;
    }
    return p->last_draw < 0.0 ||
           job__build_now_seconds() - p->last_draw >= JOB__CLI_PROGRESS_INTERVAL;
}

void job__cli_progress_draw(job__cli_progress *p, const char *fmt, ...) {
    if (p == NULL || p->tty == NULL) {
        return;
    }
    char text[LINE_MAX_BYTES];
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    /* One column short of the width: a line that fills it moves some terminals' cursor
     * to the next line, and "\r" then redraws below. */
    size_t max = p->columns > 1 ? p->columns - 1 : 1;
    if (strlen(text) > max && max < sizeof text) {
        text[max] = '\0';
    }
    /* Nothing useful is left to do when stderr itself fails. */
    (void)fprintf(p->tty, "\r\033[K%s", text);
    (void)fflush(p->tty);
    p->shown = true;
    p->last_draw = job__build_now_seconds();
}

void job__cli_progress_finish(job__cli_progress *p) {
    if (p == NULL || p->tty == NULL || !p->shown) {
        return;
    }
    (void)fputs("\r\033[K", p->tty);
    (void)fflush(p->tty);
    p->shown = false;
}

double job__cli_progress_elapsed(const job__cli_progress *p) {
    return job__build_now_seconds() - p->t_start;
}

const char *job__cli_progress_time(double seconds, char *buf, size_t size) {
    if (!isfinite(seconds) || seconds < 0.0) {
        (void)snprintf(buf, size, "?");
    } else if (seconds < 60.0) {
        (void)snprintf(buf, size, "%.1f s", seconds);
    } else {
        unsigned long s = (unsigned long)(seconds + 0.5);
        if (s < 3600) {
            (void)snprintf(buf, size, "%lu:%02lu", s / 60, s % 60);
        } else {
            (void)snprintf(buf, size, "%lu:%02lu:%02lu", s / 3600, s / 60 % 60, s % 60);
        }
    }
    return buf;
}

double job__cli_progress_eta(double elapsed, double done) {
    if (!(done >= 0.01) || done > 1.0 || !(elapsed >= 0.0)) {
        return -1.0;
    }
    return elapsed * (1.0 - done) / done;
}

/* What is left of the optimizer's run: the nearer of its time and batch limits; -1 when
 * neither is set (it stops when it converges, which no one can foresee). */
static double optimizer_left(const bvh_optimize_config *c, uint32_t batch, double seconds) {
    double left = -1.0;
    if (c->time_limit > 0.0) {
        left = c->time_limit > seconds ? c->time_limit - seconds : 0.0;
    }
    if (c->max_batches > 0 && batch > 0) {
        uint32_t todo = c->max_batches > batch ? c->max_batches - batch : 0;
        double by_batches = seconds / batch * todo;
        left = left < 0.0 || by_batches < left ? by_batches : left;
    }
    return left;
}

bool job__cli_optimize_progress_fn(void *user, uint32_t batch, double seconds, double cost) {
    job__cli_optimize_progress *op = user;
    bool stop = job__cli_interrupted();
    if (op->line != NULL && (stop || job__cli_progress_due(op->line))) {
        const job__optimize_run *run = op->run;
        double start = (double)NAN;
        if (run->trace != NULL && bvh_trace_count(run->trace) > 0) {
            start = bvh_trace_points(run->trace)[0].cost; /* batch 0: before any move */
        }
        char reduction[32], elapsed[32], left[32];
        if (start > 0.0) {
            (void)snprintf(reduction, sizeof reduction, "%+.2f%%", 100.0 * (cost - start) / start);
        } else {
            (void)snprintf(reduction, sizeof reduction, "?");
        }
        job__cli_progress_draw(
            op->line, "%s: batch %u, cost %.6g (%s), %s elapsed, %s left%s", op->label, batch, cost,
            reduction,
            job__cli_progress_time(job__cli_progress_elapsed(op->line), elapsed, sizeof elapsed),
            job__cli_progress_time(optimizer_left(&run->cfg, batch, seconds), left, sizeof left),
            stop ? "; stopping (Ctrl-C again kills)" : "");
    }
    return !stop;
}
