/* Batch rows, thresholds and the verdicts against a baseline (jobs/batch_eval.h). The
 * JSON forms are in batch_json.c, Markdown and JUnit in batch_report.c. */
#include "jobs/batch_eval.h"

#include "batch_internal.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Length of the valid UTF-8 sequence at s (1-4), or 0 when s starts an invalid one
 * (overlong forms, surrogates and code points above U+10FFFF are invalid). */
static size_t utf8_len(const unsigned char *s) {
    unsigned c = s[0];
    if (c < 0x80) {
        return 1;
    }
    size_t n = 0;
    unsigned cp = 0, min = 0;
    if ((c & 0xe0) == 0xc0) {
        n = 2;
        cp = c & 0x1f;
        min = 0x80;
    } else if ((c & 0xf0) == 0xe0) {
        n = 3;
        cp = c & 0x0f;
        min = 0x800;
    } else if ((c & 0xf8) == 0xf0) {
        n = 4;
        cp = c & 0x07;
        min = 0x10000;
    } else {
        return 0;
    }
    for (size_t k = 1; k < n; ++k) {
        if ((s[k] & 0xc0) != 0x80) {
            return 0; /* also stops at the NUL */
        }
        cp = (cp << 6) | (s[k] & 0x3f);
    }
    if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) {
        return 0;
    }
    return n;
}

bool job__batch_text_is_clean(const char *s) {
    const unsigned char *p = (const unsigned char *)s;
    while (*p) {
        size_t n = utf8_len(p);
        if (n == 0 || *p < 0x20 || *p == 0x7f) {
            return false;
        }
        p += n;
    }
    return true;
}

void job__batch_copy_clean(char *dst, size_t size, const char *src) {
    const unsigned char *p = (const unsigned char *)src;
    size_t o = 0;
    while (*p && o + 1 < size) {
        size_t n = utf8_len(p);
        if (n == 0 || *p < 0x20 || *p == 0x7f) {
            dst[o++] = '?';
            p += 1;
        } else if (o + n < size) {
            memcpy(dst + o, p, n);
            o += n;
            p += n;
        } else {
            break; /* never cut a character in half */
        }
    }
    dst[o] = '\0';
}

void job_batch_init(job_batch *batch) {
    memset(batch, 0, sizeof *batch);
}

void job_batch_release(job_batch *batch) {
    if (batch == NULL) {
        return;
    }
    free(batch->rows);
    memset(batch, 0, sizeof *batch);
}

bo_status job_batch_name_check(const char *name, bo_error *err) {
    size_t n = strlen(name);
    if (n == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "scene name is empty");
    }
    if (n >= JOB_BATCH_NAME_SIZE) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "scene name is %zu bytes long, max %d", n,
                            JOB_BATCH_NAME_SIZE - 1);
    }
    if (!job__batch_text_is_clean(name)) {
        char shown[JOB_BATCH_NAME_SIZE];
        job__batch_copy_clean(shown, sizeof shown, name);
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "scene name '%s' is not valid UTF-8 or holds control characters",
                            shown);
    }
    return BO_OK;
}

static bool number_ok(double v) {
    return isfinite(v) && v >= 0.0;
}

bo_status job_batch_add(job_batch *batch, const job_batch_row *row, bo_error *err) {
    bo_status st = job_batch_name_check(row->name, err);
    if (st != BO_OK) {
        return st;
    }
    if (job_batch_find(batch, row->name) != NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "scene '%s' is in the batch twice", row->name);
    }
    const struct {
        const char *name;
        double v;
    } nums[] = {{"sah_cost_before", row->sah_cost_before},
                {"sah_cost_after", row->sah_cost_after},
                {"render_seconds", row->render_seconds},
                {"mean_error", row->mean_error},
                {"total_seconds", row->total_seconds}};
    for (size_t k = 0; k < sizeof nums / sizeof nums[0]; ++k) {
        if (!number_ok(nums[k].v)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "scene '%s': %s is %g, need >= 0",
                                row->name, nums[k].name, nums[k].v);
        }
    }
    if (batch->n_rows == batch->cap) {
        size_t cap = batch->cap ? 2 * batch->cap : 16;
        job_batch_row *rows = realloc(batch->rows, cap * sizeof *rows);
        if (rows == NULL) {
            return bo_error_set(err, BO_ERR_NOMEM, "out of memory for %zu batch rows", cap);
        }
        batch->rows = rows;
        batch->cap = cap;
    }
    job_batch_row *dst = &batch->rows[batch->n_rows++];
    *dst = *row;
    dst->name[JOB_BATCH_NAME_SIZE - 1] = '\0';
    job__batch_copy_clean(dst->fail_reason, sizeof dst->fail_reason, row->fail_reason);
    job__batch_copy_clean(dst->error, sizeof dst->error, row->error);
    return BO_OK;
}

const job_batch_row *job_batch_find(const job_batch *batch, const char *name) {
    for (size_t k = 0; k < batch->n_rows; ++k) {
        if (strcmp(batch->rows[k].name, name) == 0) {
            return &batch->rows[k];
        }
    }
    return NULL;
}

void job_batch_thresholds_defaults(job_batch_thresholds *th) {
    th->cost_fail_pct = 1.0;
    th->cost_warn_pct = 0.2;
    th->mean_error_fail = 1e-4;
    th->comparison_fail = true;
    th->render_warn_pct = 25.0;
    th->render_warn_min_seconds = 0.05;
}

bo_status job_batch_thresholds_check(const job_batch_thresholds *th, bo_error *err) {
    const struct {
        const char *name;
        double v;
    } f[] = {{"cost_fail_pct", th->cost_fail_pct},
             {"cost_warn_pct", th->cost_warn_pct},
             {"mean_error_fail", th->mean_error_fail},
             {"render_warn_pct", th->render_warn_pct},
             {"render_warn_min_seconds", th->render_warn_min_seconds}};
    for (size_t k = 0; k < sizeof f / sizeof f[0]; ++k) {
        if (!number_ok(f[k].v)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG,
                                "threshold %s is %g, need a finite number >= 0", f[k].name, f[k].v);
        }
    }
    if (th->cost_warn_pct > th->cost_fail_pct) {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "threshold cost_warn_pct %g is above cost_fail_pct %g",
                            th->cost_warn_pct, th->cost_fail_pct);
    }
    return BO_OK;
}

const char *job_batch_verdict_name(job_batch_verdict v) {
    switch (v) {
        case JOB_BATCH_PASS:
            return "pass";
        case JOB_BATCH_WARN:
            return "warn";
        case JOB_BATCH_FAIL:
            return "fail";
    }
    return "fail";
}

static void add_reason(job_batch_row_eval *r, job_batch_verdict level, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void add_reason(job_batch_row_eval *r, job_batch_verdict level, const char *fmt, ...) {
    if (level > r->verdict) {
        r->verdict = level;
    }
    if (r->n_reasons == JOB_BATCH_MAX_REASONS) {
        return; /* the verdict still counts; more reasons than fit cannot happen today */
    }
    job_batch_reason *reason = &r->reasons[r->n_reasons++];
    reason->level = level;
    char text[JOB_BATCH_REASON_SIZE];
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    /* A cut may have split a UTF-8 character; the texts go into JSON and XML. */
    job__batch_copy_clean(reason->text, sizeof reason->text, text);
}

/* A percentage as the reasons print it: one decimal from 1 up, two below. */
static void pct_text(double pct, char *buf, size_t size) {
    if (isinf(pct)) {
        (void)snprintf(buf, size, "infinitely");
    } else {
        (void)snprintf(buf, size, fabs(pct) >= 1.0 ? "%.1f%%" : "%.2f%%", pct);
    }
}

/* How much worse now is than base, in percent of base (infinite when base is 0 and now
 * is not). */
static double worse_pct(double now, double base) {
    if (base > 0.0) {
        return 100.0 * (now - base) / base;
    }
    return now > base ? HUGE_VAL : 0.0;
}

static void check_cost(job_batch_row_eval *r, const job_batch_thresholds *th, const char *what,
                       double now, double base) {
    double pct = worse_pct(now, base);
    job_batch_verdict level = JOB_BATCH_PASS;
    double limit = 0.0;
    if (pct > th->cost_fail_pct) {
        level = JOB_BATCH_FAIL;
        limit = th->cost_fail_pct;
    } else if (pct > th->cost_warn_pct) {
        level = JOB_BATCH_WARN;
        limit = th->cost_warn_pct;
    } else {
        return;
    }
    char p[32];
    pct_text(pct, p, sizeof p);
    add_reason(r, level, "%s %.6g is %s above the baseline %.6g (%s > %g%%)", what, now, p, base,
               job_batch_verdict_name(level), limit);
}

static void check_render(job_batch_row_eval *r, const job_batch_thresholds *th, double now,
                         double base) {
    if (!(base > 0.0)) {
        return; /* not measured in the baseline */
    }
    double pct = worse_pct(now, base);
    if (pct > th->render_warn_pct && now - base > th->render_warn_min_seconds) {
        char p[32];
        pct_text(pct, p, sizeof p);
        add_reason(r, JOB_BATCH_WARN,
                   "render_seconds %.4g is %s above the baseline %.4g (warn > %g%% and > %g s)",
                   now, p, base, th->render_warn_pct, th->render_warn_min_seconds);
    }
}

/* The checks of one row that ran: cur is set; base may be NULL (not in the baseline). */
static void evaluate_row(job_batch_row_eval *r, const job_batch_thresholds *th, bool has_baseline) {
    const job_batch_row *c = &r->current;
    if (c->failed) {
        add_reason(r, JOB_BATCH_FAIL, "the scene failed (%s)%s%.200s",
                   c->fail_reason[0] ? c->fail_reason : "unknown", c->error[0] ? ": " : "",
                   c->error);
    } else if (c->compared) {
        if (th->comparison_fail && !c->pass) {
            add_reason(r, JOB_BATCH_FAIL, "the image comparison says FAIL (mean_error %.3g)",
                       c->mean_error);
        }
        if (c->mean_error > th->mean_error_fail) {
            add_reason(r, JOB_BATCH_FAIL, "mean_error %.3g is above the limit (fail > %g)",
                       c->mean_error, th->mean_error_fail);
        }
    }
    if (!has_baseline) {
        return;
    }
    if (!r->in_baseline) {
        add_reason(r, JOB_BATCH_WARN, "no baseline: the scene is new");
        return;
    }
    const job_batch_row *b = &r->baseline;
    if (c->failed || b->failed) {
        return; /* nothing to compare the numbers with */
    }
    if (c->triangles != b->triangles) {
        add_reason(r, JOB_BATCH_WARN,
                   "triangles %u differ from the baseline %u (warn on any change)", c->triangles,
                   b->triangles);
    }
    check_cost(r, th, "sah_cost_before", c->sah_cost_before, b->sah_cost_before);
    check_cost(r, th, "sah_cost_after", c->sah_cost_after, b->sah_cost_after);
    check_render(r, th, c->render_seconds, b->render_seconds);
}

void job_batch_eval_release(job_batch_eval *ev) {
    if (ev == NULL) {
        return;
    }
    free(ev->rows);
    memset(ev, 0, sizeof *ev);
}

bo_status job_batch_evaluate(const job_batch *batch, const job_batch *baseline,
                             const job_batch_thresholds *th, job_batch_eval *out, bo_error *err) {
    memset(out, 0, sizeof *out);
    job_batch_thresholds defaults;
    if (th == NULL) {
        job_batch_thresholds_defaults(&defaults);
        th = &defaults;
    }
    bo_status st = job_batch_thresholds_check(th, err);
    if (st != BO_OK) {
        return st;
    }
    size_t n_missing = 0;
    for (size_t k = 0; baseline != NULL && k < baseline->n_rows; ++k) {
        n_missing += job_batch_find(batch, baseline->rows[k].name) == NULL;
    }
    size_t n = batch->n_rows + n_missing;
    job_batch_row_eval *rows = calloc(n ? n : 1, sizeof *rows);
    if (rows == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for %zu verdicts", n);
    }
    out->rows = rows;
    out->n_rows = n;
    out->n_current = batch->n_rows;
    out->has_baseline = baseline != NULL;
    out->thresholds = *th;
    for (size_t k = 0; k < batch->n_rows; ++k) {
        job_batch_row_eval *r = &rows[k];
        const job_batch_row *b = baseline ? job_batch_find(baseline, batch->rows[k].name) : NULL;
        memcpy(r->name, batch->rows[k].name, sizeof r->name);
        r->in_batch = true;
        r->current = batch->rows[k];
        if (b != NULL) {
            r->in_baseline = true;
            r->baseline = *b;
        }
        evaluate_row(r, th, baseline != NULL);
        out->total_seconds += r->current.total_seconds;
    }
    size_t m = batch->n_rows;
    for (size_t k = 0; baseline != NULL && k < baseline->n_rows; ++k) {
        if (job_batch_find(batch, baseline->rows[k].name) != NULL) {
            continue;
        }
        job_batch_row_eval *r = &rows[m++];
        memcpy(r->name, baseline->rows[k].name, sizeof r->name);
        r->in_baseline = true;
        r->baseline = baseline->rows[k];
        add_reason(r, JOB_BATCH_FAIL, "missing: the scene is in the baseline but did not run");
    }
    for (size_t k = 0; k < n; ++k) {
        out->n_pass += rows[k].verdict == JOB_BATCH_PASS;
        out->n_warn += rows[k].verdict == JOB_BATCH_WARN;
        out->n_fail += rows[k].verdict == JOB_BATCH_FAIL;
        if (rows[k].verdict > out->overall) {
            out->overall = rows[k].verdict;
        }
    }
    return BO_OK;
}
