/* The batch verdicts (jobs/batch_eval.h) on made-up rows: each threshold trips just past
 * its boundary and not on it, new and missing scenes, failed scenes, the worst-verdict
 * summary, the reason texts, the JUnit XML (well-formed, escaped), the Markdown table, the
 * baseline round trip, and malformed baselines refused with the member named. */
#include "check.h"
#include "jobs/batch_eval.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

static job_batch_row make_row(const char *name, uint32_t triangles, double before, double after,
                              double render) {
    job_batch_row r;
    memset(&r, 0, sizeof r);
    snprintf(r.name, sizeof r.name, "%s", name);
    r.triangles = triangles;
    r.sah_cost_before = before;
    r.sah_cost_after = after;
    r.render_seconds = render;
    r.total_seconds = 1.5;
    return r;
}

static void add(job_batch *b, job_batch_row r) {
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_add(b, &r, &err), &err);
}

/* Evaluates one current row against one baseline row (base NULL: no baseline at all). */
static job_batch_verdict verdict_of(const job_batch_row *cur, const job_batch_row *base,
                                    const job_batch_thresholds *th, job_batch_eval *keep) {
    job_batch now, old;
    job_batch_init(&now);
    job_batch_init(&old);
    add(&now, *cur);
    if (base) {
        add(&old, *base);
    }
    job_batch_eval ev;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_evaluate(&now, base ? &old : NULL, th, &ev, &err), &err);
    job_batch_verdict v = ev.n_rows == 1 ? ev.rows[0].verdict : JOB_BATCH_FAIL;
    CHECK_EQ(ev.n_rows, 1);
    CHECK_EQ(ev.overall, v);
    if (keep) {
        *keep = ev;
    } else {
        job_batch_eval_release(&ev);
    }
    job_batch_release(&now);
    job_batch_release(&old);
    return v;
}

static void test_cost_thresholds(void) {
    job_batch_row base = make_row("s", 100, 1000.0, 1000.0, 1.0);
    job_batch_row cur = base;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
    /* 0.2% worse exactly: not above the warn threshold. */
    cur.sah_cost_after = 1002.0;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
    cur.sah_cost_after = nextafter(1002.0, HUGE_VAL);
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_WARN);
    /* 1% worse exactly: a warn, not a fail. */
    cur.sah_cost_after = 1010.0;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_WARN);
    cur.sah_cost_after = nextafter(1010.0, HUGE_VAL);
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_FAIL);
    /* Better than the baseline: fine. */
    cur.sah_cost_after = 900.0;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
    /* The built tree's cost is checked too. */
    cur = base;
    cur.sah_cost_before = 1020.0;
    job_batch_eval ev;
    CHECK_EQ(verdict_of(&cur, &base, NULL, &ev), JOB_BATCH_FAIL);
    CHECK_EQ(ev.rows[0].n_reasons, 1);
    CHECK_STR_EQ(ev.rows[0].reasons[0].text,
                 "sah_cost_before 1020 is 2.0% above the baseline 1000 (fail > 1%)");
    job_batch_eval_release(&ev);
    /* Settable: with 5% / 3% the 2% is a pass, 4% a warn. */
    job_batch_thresholds th;
    job_batch_thresholds_defaults(&th);
    th.cost_fail_pct = 5.0;
    th.cost_warn_pct = 3.0;
    CHECK_EQ(verdict_of(&cur, &base, &th, NULL), JOB_BATCH_PASS);
    cur.sah_cost_before = 1040.0;
    CHECK_EQ(verdict_of(&cur, &base, &th, NULL), JOB_BATCH_WARN);
    /* A zero baseline cost: anything above it is infinitely worse. */
    base.sah_cost_after = 0.0;
    cur = base;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
    cur.sah_cost_after = 1.0;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_FAIL);
}

static void test_reason_text(void) {
    job_batch_row base = make_row("s", 100, 150.0, 155.4, 1.0);
    job_batch_row cur = make_row("s", 100, 150.0, 160.2, 1.0);
    job_batch_eval ev;
    CHECK_EQ(verdict_of(&cur, &base, NULL, &ev), JOB_BATCH_FAIL);
    CHECK_EQ(ev.rows[0].n_reasons, 1);
    CHECK_EQ(ev.rows[0].reasons[0].level, JOB_BATCH_FAIL);
    CHECK_STR_EQ(ev.rows[0].reasons[0].text,
                 "sah_cost_after 160.2 is 3.1% above the baseline 155.4 (fail > 1%)");
    job_batch_eval_release(&ev);
    cur.sah_cost_after = 155.8; /* 0.26% */
    CHECK_EQ(verdict_of(&cur, &base, NULL, &ev), JOB_BATCH_WARN);
    CHECK_STR_EQ(ev.rows[0].reasons[0].text,
                 "sah_cost_after 155.8 is 0.26% above the baseline 155.4 (warn > 0.2%)");
    job_batch_eval_release(&ev);
}

static void test_image_thresholds(void) {
    job_batch_row base = make_row("s", 100, 10.0, 9.0, 1.0);
    job_batch_row cur = base;
    cur.compared = true;
    cur.pass = true;
    cur.mean_error = 1e-4; /* at the limit: fine */
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
    CHECK_EQ(verdict_of(&cur, NULL, NULL, NULL), JOB_BATCH_PASS);
    cur.mean_error = nextafter(1e-4, 1.0);
    job_batch_eval ev;
    CHECK_EQ(verdict_of(&cur, NULL, NULL, &ev), JOB_BATCH_FAIL);
    CHECK_CONTAINS(ev.rows[0].reasons[0].text, "mean_error 0.0001 is above the limit");
    CHECK_CONTAINS(ev.rows[0].reasons[0].text, "(fail > 0.0001)");
    job_batch_eval_release(&ev);
    /* The comparison's own FAIL. */
    cur.mean_error = 5e-5;
    cur.pass = false;
    CHECK_EQ(verdict_of(&cur, &base, NULL, &ev), JOB_BATCH_FAIL);
    CHECK_CONTAINS(ev.rows[0].reasons[0].text, "the image comparison says FAIL");
    job_batch_eval_release(&ev);
    job_batch_thresholds th;
    job_batch_thresholds_defaults(&th);
    th.comparison_fail = false;
    CHECK_EQ(verdict_of(&cur, &base, &th, NULL), JOB_BATCH_PASS);
    th.mean_error_fail = 1e-5;
    CHECK_EQ(verdict_of(&cur, &base, &th, NULL), JOB_BATCH_FAIL);
    /* Not compared: the error fields mean nothing. */
    cur.compared = false;
    cur.mean_error = 1.0;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
}

static void test_render_threshold(void) {
    job_batch_row base = make_row("s", 100, 10.0, 9.0, 1.0);
    job_batch_row cur = base;
    cur.render_seconds = 1.25; /* 25% slower exactly */
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
    cur.render_seconds = nextafter(1.25, 2.0);
    job_batch_eval ev;
    CHECK_EQ(verdict_of(&cur, &base, NULL, &ev), JOB_BATCH_WARN);
    CHECK_CONTAINS(ev.rows[0].reasons[0].text, "render_seconds 1.25 is 25.0% above the baseline 1");
    CHECK_CONTAINS(ev.rows[0].reasons[0].text, "(warn > 25% and > 0.05 s)");
    job_batch_eval_release(&ev);
    /* Timing never fails a row, however slow. */
    cur.render_seconds = 100.0;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_WARN);
    /* The noise floor: 4x slower but only 0.03 s more. */
    base.render_seconds = 0.01;
    cur.render_seconds = 0.04;
    CHECK_EQ(verdict_of(&cur, &base, NULL, NULL), JOB_BATCH_PASS);
    job_batch_thresholds th;
    job_batch_thresholds_defaults(&th);
    th.render_warn_min_seconds = 0.0;
    CHECK_EQ(verdict_of(&cur, &base, &th, NULL), JOB_BATCH_WARN);
    th.render_warn_pct = 400.0;
    CHECK_EQ(verdict_of(&cur, &base, &th, NULL), JOB_BATCH_PASS);
}

static void test_triangles_changed(void) {
    job_batch_row base = make_row("s", 100, 10.0, 9.0, 1.0);
    job_batch_row cur = make_row("s", 101, 10.0, 9.0, 1.0);
    job_batch_eval ev;
    CHECK_EQ(verdict_of(&cur, &base, NULL, &ev), JOB_BATCH_WARN);
    CHECK_STR_EQ(ev.rows[0].reasons[0].text,
                 "triangles 101 differ from the baseline 100 (warn on any change)");
    job_batch_eval_release(&ev);
}

static void test_failed_scene(void) {
    job_batch_row cur = make_row("broken", 0, 0.0, 0.0, 0.0);
    cur.failed = true;
    snprintf(cur.fail_reason, sizeof cur.fail_reason, "parse_error");
    snprintf(cur.error, sizeof cur.error, "broken.pov:3:7: expected '}'");
    job_batch_eval ev;
    /* A failure fails with or without a baseline, and with a failed baseline too. */
    CHECK_EQ(verdict_of(&cur, NULL, NULL, &ev), JOB_BATCH_FAIL);
    CHECK_STR_EQ(ev.rows[0].reasons[0].text,
                 "the scene failed (parse_error): broken.pov:3:7: expected '}'");
    job_batch_eval_release(&ev);
    job_batch_row base = make_row("broken", 10, 5.0, 4.0, 1.0);
    CHECK_EQ(verdict_of(&cur, &base, NULL, &ev), JOB_BATCH_FAIL);
    CHECK_EQ(ev.rows[0].n_reasons, 1); /* no cost comparison against nothing */
    job_batch_eval_release(&ev);
    /* A scene that failed in the baseline and works now: nothing to compare, a pass. */
    CHECK_EQ(verdict_of(&base, &cur, NULL, NULL), JOB_BATCH_PASS);
}

static void test_missing_and_new(void) {
    job_batch now, old;
    job_batch_init(&now);
    job_batch_init(&old);
    add(&old, make_row("a", 1, 2.0, 1.0, 1.0));
    add(&old, make_row("b", 1, 2.0, 1.0, 1.0));
    add(&now, make_row("a", 1, 2.0, 1.0, 1.0));
    add(&now, make_row("c", 1, 2.0, 1.0, 1.0));
    job_batch_eval ev;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_evaluate(&now, &old, NULL, &ev, &err), &err);
    CHECK_EQ(ev.n_rows, 3);
    CHECK_EQ(ev.n_current, 2);
    CHECK(ev.has_baseline);
    if (ev.n_rows == 3) {
        CHECK_STR_EQ(ev.rows[0].name, "a");
        CHECK_EQ(ev.rows[0].verdict, JOB_BATCH_PASS);
        CHECK_STR_EQ(ev.rows[1].name, "c");
        CHECK_EQ(ev.rows[1].verdict, JOB_BATCH_WARN);
        CHECK_STR_EQ(ev.rows[1].reasons[0].text, "no baseline: the scene is new");
        CHECK(ev.rows[1].in_batch && !ev.rows[1].in_baseline);
        CHECK_STR_EQ(ev.rows[2].name, "b");
        CHECK_EQ(ev.rows[2].verdict, JOB_BATCH_FAIL);
        CHECK(!ev.rows[2].in_batch && ev.rows[2].in_baseline);
        CHECK_CONTAINS(ev.rows[2].reasons[0].text, "missing");
    }
    CHECK_EQ(ev.n_pass, 1);
    CHECK_EQ(ev.n_warn, 1);
    CHECK_EQ(ev.n_fail, 1);
    CHECK_EQ(ev.overall, JOB_BATCH_FAIL);
    CHECK_DBL_EQ(ev.total_seconds, 3.0);
    job_batch_eval_release(&ev);
    /* No baseline at all: new scenes are no warning. */
    CHECK_OK(job_batch_evaluate(&now, NULL, NULL, &ev, &err), &err);
    CHECK_EQ(ev.n_rows, 2);
    CHECK_EQ(ev.overall, JOB_BATCH_PASS);
    CHECK(!ev.has_baseline);
    job_batch_eval_release(&ev);
    job_batch_release(&now);
    job_batch_release(&old);
}

static void test_summary_worst(void) {
    job_batch now, old;
    job_batch_init(&now);
    job_batch_init(&old);
    job_batch_eval ev;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_evaluate(&now, &old, NULL, &ev, &err), &err);
    CHECK_EQ(ev.n_rows, 0);
    CHECK_EQ(ev.overall, JOB_BATCH_PASS);
    job_batch_eval_release(&ev);
    add(&old, make_row("a", 1, 100.0, 100.0, 1.0));
    add(&old, make_row("b", 1, 100.0, 100.0, 1.0));
    add(&old, make_row("c", 1, 100.0, 100.0, 1.0));
    add(&now, make_row("a", 1, 100.0, 100.0, 1.0));
    add(&now, make_row("b", 1, 100.0, 100.5, 1.0)); /* warn */
    add(&now, make_row("c", 1, 100.0, 100.0, 1.0));
    CHECK_OK(job_batch_evaluate(&now, &old, NULL, &ev, &err), &err);
    CHECK_EQ(ev.overall, JOB_BATCH_WARN);
    CHECK_EQ(ev.n_pass, 2);
    CHECK_EQ(ev.n_warn, 1);
    job_batch_eval_release(&ev);
    now.rows[2].sah_cost_after = 150.0; /* fail */
    CHECK_OK(job_batch_evaluate(&now, &old, NULL, &ev, &err), &err);
    CHECK_EQ(ev.overall, JOB_BATCH_FAIL);
    CHECK_EQ(ev.n_pass, 1);
    CHECK_EQ(ev.n_warn, 1);
    CHECK_EQ(ev.n_fail, 1);
    CHECK_STR_EQ(job_batch_verdict_name(ev.overall), "fail");
    job_batch_eval_release(&ev);
    job_batch_release(&now);
    job_batch_release(&old);
}

static void test_thresholds_checked(void) {
    job_batch_thresholds th;
    job_batch_thresholds_defaults(&th);
    CHECK_DBL_EQ(th.cost_fail_pct, 1.0);
    CHECK_DBL_EQ(th.cost_warn_pct, 0.2);
    CHECK_DBL_EQ(th.mean_error_fail, 1e-4);
    CHECK_DBL_EQ(th.render_warn_pct, 25.0);
    CHECK(th.comparison_fail);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_thresholds_check(&th, &err), &err);
    th.cost_warn_pct = 2.0;
    CHECK_EQ(job_batch_thresholds_check(&th, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "cost_warn_pct 2 is above cost_fail_pct 1");
    job_batch_thresholds_defaults(&th);
    th.render_warn_pct = -1.0;
    bo_error_clear(&err);
    job_batch now;
    job_batch_init(&now);
    job_batch_eval ev;
    CHECK_EQ(job_batch_evaluate(&now, NULL, &th, &ev, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "render_warn_pct");
    CHECK(ev.rows == NULL && ev.n_rows == 0);
    th.render_warn_pct = (double)NAN;
    bo_error_clear(&err);
    CHECK_EQ(job_batch_thresholds_check(&th, &err), BO_ERR_INVALID_ARG);
}

static void test_rows_checked(void) {
    job_batch b;
    job_batch_init(&b);
    bo_error err;
    bo_error_clear(&err);
    job_batch_row r = make_row("", 1, 1.0, 1.0, 1.0);
    CHECK_EQ(job_batch_add(&b, &r, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "empty");
    bo_error_clear(&err);
    r = make_row("bad\xff", 1, 1.0, 1.0, 1.0);
    CHECK_EQ(job_batch_add(&b, &r, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "not valid UTF-8");
    bo_error_clear(&err);
    r = make_row("tab\there", 1, 1.0, 1.0, 1.0);
    CHECK_EQ(job_batch_name_check(r.name, &err), BO_ERR_INVALID_ARG);
    bo_error_clear(&err);
    CHECK_OK(job_batch_name_check("gr\xc3\xbc\xc3\x9f", &err), &err);
    CHECK_EQ(job_batch_name_check("\xc0\xaf", &err), BO_ERR_INVALID_ARG); /* overlong '/' */
    bo_error_clear(&err);
    r = make_row("x", 1, 1.0, (double)NAN, 1.0);
    CHECK_EQ(job_batch_add(&b, &r, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "sah_cost_after");
    bo_error_clear(&err);
    r = make_row("x", 1, 1.0, 1.0, 1.0);
    snprintf(r.error, sizeof r.error, "line\nbreak \xe2\x82 cut");
    CHECK_OK(job_batch_add(&b, &r, &err), &err);
    CHECK_STR_EQ(b.rows[0].error, "line?break ?? cut");
    CHECK_EQ(job_batch_add(&b, &r, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "twice");
    CHECK(job_batch_find(&b, "x") == &b.rows[0]);
    CHECK(job_batch_find(&b, "y") == NULL);
    job_batch_release(&b);
}

/* ---- a small XML well-formedness check: tags nest and match, attributes are quoted and
 * unique-ish, text and values hold only the five entities and character references, and
 * there is one root element. ---- */

static bool xml_entity_ok(const char *p, const char **end) {
    static const char *const names[] = {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"};
    for (size_t k = 0; k < 5; ++k) {
        if (strncmp(p, names[k], strlen(names[k])) == 0) {
            *end = p + strlen(names[k]);
            return true;
        }
    }
    if (p[1] == '#') {
        const char *q = p + 2;
        while (*q >= '0' && *q <= '9') {
            ++q;
        }
        if (q > p + 2 && *q == ';') {
            *end = q + 1;
            return true;
        }
    }
    return false;
}

static bool xml_well_formed(const char *xml) {
    const char *stack[32];
    size_t depth_len[32];
    int depth = 0, roots = 0;
    const char *p = xml;
    if (strncmp(p, "<?xml ", 6) == 0) {
        p = strstr(p, "?>");
        if (!p) {
            return false;
        }
        p += 2;
    }
    while (*p) {
        if (*p == '&') {
            if (!xml_entity_ok(p, &p)) {
                fprintf(stderr, "bad entity at: %.20s\n", p);
                return false;
            }
            continue;
        }
        if (*p == '>') {
            fprintf(stderr, "raw '>' in text at: %.20s\n", p);
            return false;
        }
        if (*p != '<') {
            if ((unsigned char)*p < 0x20 && *p != '\n' && *p != '\t' && *p != '\r') {
                return false;
            }
            if (depth == 0 && *p != '\n' && *p != ' ') {
                return false; /* text outside the root */
            }
            ++p;
            continue;
        }
        bool closing = p[1] == '/';
        const char *name = p + (closing ? 2 : 1);
        size_t n = strspn(name, "abcdefghijklmnopqrstuvwxyz-_ABCDEFGHIJKLMNOPQRSTUVWXYZ");
        if (n == 0) {
            return false;
        }
        p = name + n;
        while (!closing && (*p == ' ')) {
            ++p;
            size_t an = strspn(p, "abcdefghijklmnopqrstuvwxyz-_");
            if (an == 0 || p[an] != '=' || p[an + 1] != '"') {
                break;
            }
            p += an + 2;
            while (*p && *p != '"') {
                if (*p == '<') {
                    return false;
                }
                if (*p != '&') {
                    ++p;
                } else if (!xml_entity_ok(p, &p)) {
                    return false;
                }
            }
            if (*p != '"') {
                return false;
            }
            ++p;
        }
        bool empty = !closing && p[0] == '/' && p[1] == '>';
        if (empty) {
            p += 2;
        } else if (*p == '>') {
            ++p;
        } else {
            fprintf(stderr, "bad tag at: %.30s\n", name);
            return false;
        }
        if (closing) {
            if (depth == 0 || depth_len[depth - 1] != n || strncmp(stack[depth - 1], name, n)) {
                fprintf(stderr, "mismatched </%.*s>\n", (int)n, name);
                return false;
            }
            --depth;
        } else if (!empty) {
            if (depth == 0) {
                ++roots;
            }
            if (depth == 32) {
                return false;
            }
            stack[depth] = name;
            depth_len[depth++] = n;
        } else if (depth == 0) {
            ++roots;
        }
    }
    return depth == 0 && roots == 1;
}

static int count(const char *hay, const char *needle) {
    int n = 0;
    for (const char *p = strstr(hay, needle); p; p = strstr(p + 1, needle)) {
        ++n;
    }
    return n;
}

/* A batch of three against a baseline of three: pass, warn (new), fail (cost), missing. */
static void sample_eval(job_batch_eval *ev) {
    job_batch now, old;
    job_batch_init(&now);
    job_batch_init(&old);
    add(&old, make_row("a&b<c>", 10, 100.0, 90.0, 1.0));
    add(&old, make_row("quote\"'s", 10, 100.0, 90.0, 1.0));
    add(&old, make_row("gone", 10, 100.0, 90.0, 1.0));
    add(&now, make_row("a&b<c>", 10, 100.0, 95.0, 1.0));
    add(&now, make_row("quote\"'s", 10, 100.0, 90.0, 1.0));
    add(&now, make_row("new|pipe", 10, 100.0, 90.0, 1.0));
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_evaluate(&now, &old, NULL, ev, &err), &err);
    job_batch_release(&now);
    job_batch_release(&old);
}

static void test_junit(void) {
    job_batch_eval ev;
    sample_eval(&ev);
    char *xml = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_report_junit(&ev, &xml, &err), &err);
    CHECK(xml != NULL);
    if (xml) {
        CHECK(xml_well_formed(xml));
        CHECK_EQ(count(xml, "<testsuite "), 1);
        CHECK_CONTAINS(xml, "<testsuite name=\"bvhopt-batch\" tests=\"4\" failures=\"2\"");
        CHECK_EQ(count(xml, "<testcase "), 4);
        CHECK_EQ(count(xml, "<failure "), 2);
        CHECK_EQ(count(xml, "<system-out>"), 1);
        CHECK_CONTAINS(xml, "name=\"a&amp;b&lt;c&gt;\"");
        CHECK_CONTAINS(xml, "name=\"quote&quot;&apos;s\"");
        CHECK(strstr(xml, "a&b") == NULL);
        CHECK_CONTAINS(xml, "message=\"sah_cost_after 95 is 5.6% above the baseline 90 (fail "
                            "&gt; 1%)\"");
        CHECK_CONTAINS(xml, "<system-out>warn: no baseline: the scene is new</system-out>");
        CHECK_CONTAINS(xml, "<property name=\"verdict\" value=\"fail\"/>");
        printf("%s", xml);
    }
    free(xml);
    /* A hostile error text stays inside its element. */
    job_batch now;
    job_batch_init(&now);
    job_batch_row r = make_row("x", 0, 0.0, 0.0, 0.0);
    r.failed = true;
    snprintf(r.fail_reason, sizeof r.fail_reason, "internal");
    snprintf(r.error, sizeof r.error, "]]></failure><x a=\"1\">&\x01");
    add(&now, r);
    job_batch_eval_release(&ev);
    CHECK_OK(job_batch_evaluate(&now, NULL, NULL, &ev, &err), &err);
    CHECK_OK(job_batch_report_junit(&ev, &xml, &err), &err);
    if (xml) {
        CHECK(xml_well_formed(xml));
        CHECK_EQ(count(xml, "<failure "), 1);
        CHECK(strstr(xml, "<x a") == NULL);
    }
    free(xml);
    job_batch_release(&now);
    job_batch_eval_release(&ev);
}

static void test_markdown(void) {
    job_batch_eval ev;
    sample_eval(&ev);
    char *md = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_report_markdown(&ev, &md, &err), &err);
    if (md) {
        CHECK_EQ(strncmp(md, "## bvhopt batch: FAIL\n", 22), 0);
        CHECK_CONTAINS(md, "4 scenes: 1 pass, 1 warn, 2 fail; against a baseline;");
        CHECK_CONTAINS(md, "| new\\|pipe | warn | 10 | 100 | 90 | - | 1 | - | warn: no baseline");
        CHECK_CONTAINS(md, "| a&amp;b&lt;c> | fail | 10 | 100 | 95 | 90 |");
        CHECK_CONTAINS(md, "(fail > 1%) |\n");
        CHECK_CONTAINS(md, "| gone | fail | (missing) | - | - | 90 |");
        /* Every table line has the same number of unescaped '|'. */
        for (const char *line = strstr(md, "| scene"); line && *line;) {
            const char *end = strchr(line, '\n');
            int bars = 0;
            for (const char *p = line; p < end; ++p) {
                bars += *p == '|' && (p == line || p[-1] != '\\');
            }
            CHECK_EQ(bars, 10);
            line = end + 1;
        }
        printf("%s", md);
    }
    free(md);
    job_batch_eval_release(&ev);
}

/* A batch whose jobs ran on daemons says where, in a column of its own; a batch run in
 * one process (no ran_on anywhere) keeps the table as it was. */
static void test_markdown_ran_on(void) {
    job_batch_eval ev;
    sample_eval(&ev);
    size_t named = 0;
    for (size_t k = 0; k < ev.n_rows; ++k) {
        if (ev.rows[k].in_batch && named == 0) {
            snprintf(ev.rows[k].current.ran_on, sizeof ev.rows[k].current.ran_on, "d|1/ab");
            named++;
        }
    }
    CHECK_EQ(named, 1);
    char *md = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_report_markdown(&ev, &md, &err), &err);
    if (md) {
        CHECK_CONTAINS(md, "| reasons | ran on |\n");
        CHECK_CONTAINS(md, " d\\|1/ab |\n"); /* escaped like every other cell */
        CHECK_CONTAINS(md, " - |\n");        /* the rows that name no daemon */
        for (const char *line = strstr(md, "| scene"); line && *line;) {
            const char *end = strchr(line, '\n');
            int bars = 0;
            for (const char *p = line; p < end; ++p) {
                bars += *p == '|' && (p == line || p[-1] != '\\');
            }
            CHECK_EQ(bars, 11);
            line = end + 1;
        }
    }
    free(md);
    job_batch_eval_release(&ev);
}

static bool rows_equal(const job_batch_row *a, const job_batch_row *b) {
    return strcmp(a->name, b->name) == 0 && a->failed == b->failed &&
           strcmp(a->fail_reason, b->fail_reason) == 0 && strcmp(a->error, b->error) == 0 &&
           a->triangles == b->triangles && a->sah_cost_before == b->sah_cost_before &&
           a->sah_cost_after == b->sah_cost_after && a->render_seconds == b->render_seconds &&
           a->compared == b->compared && a->pass == b->pass && a->mean_error == b->mean_error &&
           a->total_seconds == b->total_seconds && strcmp(a->ran_on, b->ran_on) == 0;
}

static void test_baseline_round_trip(void) {
    job_batch b;
    job_batch_init(&b);
    job_batch_row r = make_row("demo_gem_trio", 4242, 123.456789012345, 0.1, 1e-300);
    r.compared = true;
    r.pass = true;
    r.mean_error = 3.0e-5;
    r.total_seconds = 2.0 / 3.0;
    snprintf(r.ran_on, sizeof r.ran_on, "render-07/3fa92c01d4e6b7a8");
    add(&b, r);
    r = make_row("a&b<c> \xc3\xa9", 4294967295u, 0.0, 0.0, 0.0);
    r.failed = true;
    snprintf(r.fail_reason, sizeof r.fail_reason, "parse_error");
    snprintf(r.error, sizeof r.error, "x.pov:1:2: \"quoted\" \\ back");
    add(&b, r);
    char *text = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_batch_baseline_json(&b, &text, &err), &err);
    job_batch back;
    CHECK_OK(job_batch_baseline_parse(text, strlen(text), "b.json", &back, &err), &err);
    CHECK_EQ(back.n_rows, 2);
    for (size_t k = 0; k < back.n_rows && k < 2; ++k) {
        CHECK(rows_equal(&b.rows[k], &back.rows[k]));
    }
    job_batch_release(&back);
    free(text);
    /* The report form reads back as the same baseline (its verdicts and the missing
     * scenes are not rows). */
    job_batch old;
    job_batch_init(&old);
    add(&old, make_row("gone", 1, 1.0, 1.0, 1.0));
    job_batch_eval ev;
    CHECK_OK(job_batch_evaluate(&b, &old, NULL, &ev, &err), &err);
    CHECK_OK(job_batch_report_json(&ev, &text, &err), &err);
    CHECK_CONTAINS(text, "\"missing\"");
    CHECK_CONTAINS(text, "\"verdict\": \"fail\"");
    CHECK_OK(job_batch_baseline_parse(text, strlen(text), "r.json", &back, &err), &err);
    CHECK_EQ(back.n_rows, 2);
    for (size_t k = 0; k < back.n_rows && k < 2; ++k) {
        CHECK(rows_equal(&b.rows[k], &back.rows[k]));
    }
    job_batch_release(&back);
    free(text);
    job_batch_eval_release(&ev);
    job_batch_release(&old);
    job_batch_release(&b);
}

#define ROW_OK                                                                                     \
    "\"status\": \"ok\", \"triangles\": 12, \"sah_cost_before\": 3.5, \"sah_cost_after\": 3, "     \
    "\"render_seconds\": 0.1, \"compared\": false, \"pass\": false, \"mean_error\": 0, "           \
    "\"total_seconds\": 1"
#define DOC(scenes) "{\"format\": \"bvhopt-batch\", \"version\": 1, \"scenes\": [" scenes "]}"

static void expect_bad(const char *text, bo_status want, const char *needle) {
    job_batch out;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_batch_baseline_parse(text, strlen(text), "b.json", &out, &err);
    CHECK_EQ(st, want);
    CHECK_CONTAINS(err.message, needle);
    CHECK(out.rows == NULL && out.n_rows == 0);
    if (st != want || !strstr(err.message, needle)) {
        fprintf(stderr, "  (baseline: %s)\n", text);
    }
}

static void test_bad_baselines(void) {
    job_batch out;
    bo_error err;
    bo_error_clear(&err);
    const char *good = DOC("{\"name\": \"a\", " ROW_OK "}");
    CHECK_OK(job_batch_baseline_parse(good, strlen(good), "b.json", &out, &err), &err);
    CHECK_EQ(out.n_rows, 1);
    CHECK_DBL_EQ(out.n_rows ? out.rows[0].sah_cost_after : 0.0, 3.0); /* an integer is a number */
    job_batch_release(&out);

    expect_bad("not json", BO_ERR_PARSE, "b.json:1:");
    expect_bad("{\"format\": \"bvhopt-batch\",\n  \"version\": 1,\n  \"scenes\": [}", BO_ERR_PARSE,
               "b.json:3:");
    expect_bad("[]", BO_ERR_INVALID_ARG, "b.json: expected a JSON object");
    expect_bad("{\"version\": 1, \"scenes\": []}", BO_ERR_INVALID_ARG,
               "b.json: format: expected \"bvhopt-batch\", got nothing (missing)");
    expect_bad("{\"format\": \"other\", \"version\": 1, \"scenes\": []}", BO_ERR_INVALID_ARG,
               "format: expected \"bvhopt-batch\", got a string");
    expect_bad("{\"format\": \"bvhopt-batch\", \"version\": 2, \"scenes\": []}", BO_ERR_INVALID_ARG,
               "version: expected 1, got 2");
    expect_bad("{\"format\": \"bvhopt-batch\", \"version\": 1, \"scenes\": {}}", BO_ERR_INVALID_ARG,
               "scenes: expected an array, got an object");
    expect_bad("{\"format\": \"bvhopt-batch\", \"version\": 1, \"scenes\": [], \"extra\": 1}",
               BO_ERR_INVALID_ARG, "b.json: extra: unknown member");
    expect_bad(DOC("3"), BO_ERR_INVALID_ARG, "scenes[0]: expected an object, got an integer");
    expect_bad(DOC("{" ROW_OK "}"), BO_ERR_INVALID_ARG,
               "scenes[0].name: expected a string, got nothing (missing)");
    expect_bad(DOC("{\"name\": \"\", " ROW_OK "}"), BO_ERR_INVALID_ARG,
               "scenes[0].name: scene name is empty");
    expect_bad(DOC("{\"name\": \"a\", " ROW_OK ", \"sah_cost_afer\": 1}"), BO_ERR_INVALID_ARG,
               "scenes[0].sah_cost_afer: unknown member");
    expect_bad(DOC("{\"name\": \"a\", \"status\": \"maybe\", \"triangles\": 1}"),
               BO_ERR_INVALID_ARG, "scenes[0].status: expected \"ok\" or \"failed\", got a string");
    expect_bad(DOC("{\"name\": \"a\", \"status\": \"ok\", \"triangles\": 1.5}"), BO_ERR_INVALID_ARG,
               "scenes[0].triangles: expected an integer in 0..4294967295, got a number");
    expect_bad(DOC("{\"name\": \"a\", \"status\": \"ok\", \"triangles\": -1}"), BO_ERR_INVALID_ARG,
               "scenes[0].triangles: expected an integer");
    expect_bad(DOC("{\"name\": \"a\", \"status\": \"ok\", \"triangles\": 1, \"sah_cost_before\": "
                   "\"1\"}"),
               BO_ERR_INVALID_ARG,
               "scenes[0].sah_cost_before: expected a number >= 0, got a string");
    expect_bad(DOC("{\"name\": \"a\", " ROW_OK "}, {\"name\": \"b\", \"status\": \"ok\", "
                   "\"triangles\": 1, \"sah_cost_before\": 1, \"sah_cost_after\": 1, "
                   "\"render_seconds\": -0.5}"),
               BO_ERR_INVALID_ARG, "scenes[1].render_seconds: expected a number >= 0, got -0.5");
    expect_bad(
        DOC("{\"name\": \"a\", \"status\": \"ok\", \"triangles\": 1, \"sah_cost_before\": 1, "
            "\"sah_cost_after\": 1, \"render_seconds\": 1}"),
        BO_ERR_INVALID_ARG, "scenes[0].compared: expected true or false, got nothing");
    expect_bad(DOC("{\"name\": \"a\", \"fail_reason\": 3, " ROW_OK "}"), BO_ERR_INVALID_ARG,
               "scenes[0].fail_reason: expected a string or null, got an integer");
    expect_bad(DOC("{\"name\": \"a\", " ROW_OK "}, {\"name\": \"a\", " ROW_OK "}"),
               BO_ERR_INVALID_ARG, "scenes[1].name: scene 'a' appears twice");
    expect_bad("{\"format\": \"bvhopt-batch\", \"format\": \"bvhopt-batch\"}", BO_ERR_PARSE,
               "duplicate");
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_cost_thresholds),
        BO_TEST(test_reason_text),
        BO_TEST(test_image_thresholds),
        BO_TEST(test_render_threshold),
        BO_TEST(test_triangles_changed),
        BO_TEST(test_failed_scene),
        BO_TEST(test_missing_and_new),
        BO_TEST(test_summary_worst),
        BO_TEST(test_thresholds_checked),
        BO_TEST(test_rows_checked),
        BO_TEST(test_junit),
        BO_TEST(test_markdown),
        BO_TEST(test_markdown_ran_on),
        BO_TEST(test_baseline_round_trip),
        BO_TEST(test_bad_baselines),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
