/* The Markdown summary and the JUnit XML of a batch evaluation (jobs/batch_eval.h). */
#include "jobs/batch_eval.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A growing text; the first failed allocation sticks (nomem) and later appends do
 * nothing. */
typedef struct text_buf {
    char *p;
    size_t n, cap;
    bool nomem;
} text_buf;

static bool reserve(text_buf *b, size_t extra) {
    if (b->nomem) {
        return false;
    }
    if (b->n + extra + 1 <= b->cap) {
        return true;
    }
    size_t cap = b->cap ? b->cap : 1024;
    while (cap < b->n + extra + 1) {
        cap *= 2;
    }
    char *p = realloc(b->p, cap);
    if (p == NULL) {
        b->nomem = true;
        return false;
    }
    b->p = p;
    b->cap = cap;
    return true;
}

static void put_bytes(text_buf *b, const char *s, size_t n) {
    if (reserve(b, n)) {
        memcpy(b->p + b->n, s, n);
        b->n += n;
        b->p[b->n] = '\0';
    }
}

static void put_str(text_buf *b, const char *s) {
    put_bytes(b, s, strlen(s));
}

static void put_fmt(text_buf *b, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static void put_fmt(text_buf *b, const char *fmt, ...) {
    va_list ap, aq;
    va_start(ap, fmt);
    va_copy(aq, ap);
    int n = vsnprintf(NULL, 0, fmt, aq);
    va_end(aq);
    if (n < 0) {
        b->nomem = true; /* an encoding error: cannot happen with our formats */
    } else if (reserve(b, (size_t)n)) {
        (void)vsnprintf(b->p + b->n, (size_t)n + 1, fmt, ap);
        b->n += (size_t)n;
    }
    va_end(ap);
}

static bo_status finish(text_buf *b, const char *what, char **out, bo_error *err) {
    if (!reserve(b, 0)) {
        free(b->p);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the batch %s", what);
    }
    b->p[b->n] = '\0';
    *out = b->p;
    return BO_OK;
}

/* ---- Markdown ---- */

/* Text inside a table cell: '|' and '\' escaped, '<' and '&' as entities (renderers would
 * take them for HTML), line breaks as spaces. A '>' inside a line is plain text. */
static void put_md(text_buf *b, const char *s) {
    for (; *s; ++s) {
        switch (*s) {
            case '|':
                put_str(b, "\\|");
                break;
            case '\\':
                put_str(b, "\\\\");
                break;
            case '<':
                put_str(b, "&lt;");
                break;
            case '&':
                put_str(b, "&amp;");
                break;
            case '\n':
            case '\r':
            case '\t':
                put_str(b, " ");
                break;
            default:
                put_bytes(b, s, 1);
        }
    }
}

static void put_reasons_md(text_buf *b, const job_batch_row_eval *r) {
    for (size_t k = 0; k < r->n_reasons; ++k) {
        put_str(b, k ? "; " : "");
        put_str(b, job_batch_verdict_name(r->reasons[k].level));
        put_str(b, ": ");
        put_md(b, r->reasons[k].text);
    }
}

static void put_md_row(text_buf *b, const job_batch_row_eval *r, bool ran_on_column) {
    const job_batch_row *c = &r->current;
    bool numbers = r->in_batch && !c->failed;
    put_str(b, "| ");
    put_md(b, r->name);
    put_fmt(b, " | %s | ", job_batch_verdict_name(r->verdict));
    if (numbers) {
        put_fmt(b, "%u | %.6g | %.6g | ", c->triangles, c->sah_cost_before, c->sah_cost_after);
    } else {
        put_str(b, r->in_batch ? "- | - | - | " : "(missing) | - | - | ");
    }
    if (r->in_baseline && !r->baseline.failed) {
        put_fmt(b, "%.6g | ", r->baseline.sah_cost_after);
    } else {
        put_str(b, "- | ");
    }
    if (numbers) {
        put_fmt(b, "%.4g | ", c->render_seconds);
    } else {
        put_str(b, "- | ");
    }
    if (numbers && c->compared) {
        put_fmt(b, "%.3g (%s) | ", c->mean_error, c->pass ? "PASS" : "FAIL");
    } else {
        put_str(b, "- | ");
    }
    put_reasons_md(b, r);
    put_str(b, r->n_reasons ? " |" : "|");
    if (ran_on_column) {
        put_str(b, " ");
        put_md(b, r->in_batch && c->ran_on[0] ? c->ran_on : "-");
        put_str(b, " |");
    }
    put_str(b, "\n");
}

bo_status job_batch_report_markdown(const job_batch_eval *ev, char **out, bo_error *err) {
    *out = NULL;
    text_buf b = {NULL, 0, 0, false};
    const char *v = ev->overall == JOB_BATCH_FAIL   ? "FAIL"
                    : ev->overall == JOB_BATCH_WARN ? "WARN"
                                                    : "PASS";
    put_fmt(&b, "## bvhopt batch: %s\n\n", v);
    put_fmt(&b, "%zu scenes: %zu pass, %zu warn, %zu fail; %s; %.2f s in all.\n\n", ev->n_rows,
            ev->n_pass, ev->n_warn, ev->n_fail,
            ev->has_baseline ? "against a baseline" : "no baseline given", ev->total_seconds);
    /* A batch spread over daemons says where each scene ran. */
    bool ran_on = false;
    for (size_t k = 0; k < ev->n_rows; ++k) {
        ran_on = ran_on || (ev->rows[k].in_batch && ev->rows[k].current.ran_on[0] != '\0');
    }
    put_str(&b, "| scene | verdict | triangles | SAH cost before | SAH cost after | "
                "baseline after | render s | mean error | reasons |");
    put_str(&b, ran_on ? " ran on |\n" : "\n");
    put_str(&b, ran_on ? "|---|---|---:|---:|---:|---:|---:|---|---|---|\n"
                       : "|---|---|---:|---:|---:|---:|---:|---|---|\n");
    for (size_t k = 0; k < ev->n_rows; ++k) {
        put_md_row(&b, &ev->rows[k], ran_on);
    }
    return finish(&b, "Markdown", out, err);
}

/* ---- JUnit XML ---- */

/* XML text or attribute value: the five entities, tab and line breaks as character
 * references (kept in attributes), any other control character (not allowed in XML 1.0)
 * as '?'. The input is UTF-8 (the batch texts are cleaned when stored). */
static void put_xml(text_buf *b, const char *s) {
    for (; *s; ++s) {
        unsigned char c = (unsigned char)*s;
        switch (c) {
            case '&':
                put_str(b, "&amp;");
                break;
            case '<':
                put_str(b, "&lt;");
                break;
            case '>':
                put_str(b, "&gt;");
                break;
            case '"':
                put_str(b, "&quot;");
                break;
            case '\'':
                put_str(b, "&apos;");
                break;
            case '\t':
                put_str(b, "&#9;");
                break;
            case '\n':
                put_str(b, "&#10;");
                break;
            case '\r':
                put_str(b, "&#13;");
                break;
            default:
                if (c < 0x20 || c == 0x7f) {
                    put_str(b, "?");
                } else {
                    put_bytes(b, s, 1);
                }
        }
    }
}

/* The reasons of level `level`, one "level: text" per line. */
static void put_xml_reasons(text_buf *b, const job_batch_row_eval *r, job_batch_verdict level) {
    bool first = true;
    for (size_t k = 0; k < r->n_reasons; ++k) {
        if (r->reasons[k].level != level) {
            continue;
        }
        put_str(b, first ? "" : "\n");
        first = false;
        put_str(b, job_batch_verdict_name(level));
        put_str(b, ": ");
        put_xml(b, r->reasons[k].text);
    }
}

static const char *first_reason(const job_batch_row_eval *r, job_batch_verdict level) {
    for (size_t k = 0; k < r->n_reasons; ++k) {
        if (r->reasons[k].level == level) {
            return r->reasons[k].text;
        }
    }
    return "";
}

static void put_property(text_buf *b, const char *indent, const char *name, const char *value) {
    put_fmt(b, "%s<property name=\"", indent);
    put_xml(b, name);
    put_str(b, "\" value=\"");
    put_xml(b, value);
    put_str(b, "\"/>\n");
}

static void put_testcase(text_buf *b, const job_batch_row_eval *r) {
    put_str(b, "  <testcase classname=\"bvhopt-batch\" name=\"");
    put_xml(b, r->name);
    put_fmt(b, "\" time=\"%.3f\">\n", r->in_batch ? r->current.total_seconds : 0.0);
    put_str(b, "    <properties>\n");
    put_property(b, "      ", "verdict", job_batch_verdict_name(r->verdict));
    if (r->in_batch && !r->current.failed) {
        char num[64];
        (void)snprintf(num, sizeof num, "%.17g", r->current.sah_cost_after);
        put_property(b, "      ", "sah_cost_after", num);
    }
    put_str(b, "    </properties>\n");
    if (r->verdict == JOB_BATCH_FAIL) {
        put_str(b, "    <failure type=\"fail\" message=\"");
        put_xml(b, first_reason(r, JOB_BATCH_FAIL));
        put_str(b, "\">");
        put_xml_reasons(b, r, JOB_BATCH_FAIL);
        put_str(b, "</failure>\n");
    }
    bool warns = false;
    for (size_t k = 0; k < r->n_reasons; ++k) {
        warns = warns || r->reasons[k].level == JOB_BATCH_WARN;
    }
    if (warns) {
        put_str(b, "    <system-out>");
        put_xml_reasons(b, r, JOB_BATCH_WARN);
        put_str(b, "</system-out>\n");
    }
    put_str(b, "  </testcase>\n");
}

bo_status job_batch_report_junit(const job_batch_eval *ev, char **out, bo_error *err) {
    *out = NULL;
    text_buf b = {NULL, 0, 0, false};
    put_str(&b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    put_fmt(&b,
            "<testsuite name=\"bvhopt-batch\" tests=\"%zu\" failures=\"%zu\" errors=\"0\" "
            "skipped=\"0\" time=\"%.3f\">\n",
            ev->n_rows, ev->n_fail, ev->total_seconds);
    put_str(&b, "  <properties>\n");
    put_property(&b, "    ", "verdict", job_batch_verdict_name(ev->overall));
    put_property(&b, "    ", "baseline", ev->has_baseline ? "true" : "false");
    char num[32];
    (void)snprintf(num, sizeof num, "%zu", ev->n_warn);
    put_property(&b, "    ", "warnings", num);
    put_str(&b, "  </properties>\n");
    for (size_t k = 0; k < ev->n_rows; ++k) {
        put_testcase(&b, &ev->rows[k]);
    }
    put_str(&b, "</testsuite>\n");
    return finish(&b, "JUnit XML", out, err);
}
