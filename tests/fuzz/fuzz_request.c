/* Fuzz target: the request path of bvhoptd, from the bytes of one request to a job spec.
 *
 * One input is one request, its fields on lines:
 *   METHOD \n PATH \n QUERY \n CONTENT-TYPE \n IF-NONE-MATCH \n ACCEPT \n BODY...
 * (the body is the rest, newlines included; a field missing from a short input is an
 * absent header). PATH and QUERY are raw: they are decoded as MHD does with the daemon's
 * unescape callback (svc_unescape), the query split at '&' and '=', '+' as a space.
 * One target for all of it, because one request crosses all of it and each parser is
 * cheap; the fields are lines so that seeds stay readable.
 *
 * Invariants checked:
 *   - svc_unescape equals a reference decoder (%XX except %00; malformed escapes kept),
 *     never grows the text and never puts a NUL in it.
 *   - svc_route_match agrees with an independent matcher (whole segments, ids by their
 *     rules), the matched route prints back to exactly the decoded path, so no "..",
 *     "//", trailing slash or malformed id reaches a handler; its allow list and
 *     method_allowed are the OpenAPI ones; only /healthz and /readyz are public.
 *   - svc_parse_uint equals strtoull on digits-only text (at most 19 characters) in
 *     range; a ?state= value job_state_parse accepts is spelled as job_state_name does;
 *     svc_media_parse ignores case and parameters; svc_etag_matches finds the version
 *     svc_etag_version reads; svc_accepts_event_stream is a caseless search; svc_copy is
 *     a NUL-terminated prefix.
 *   - job_spec_set either sets a field or fails with INVALID_ARG naming the key and
 *     leaving the spec as it was. job_spec_from_json fails with PARSE exactly when jansson
 *     refuses the text, else succeeds or fails with INVALID_ARG.
 *   - Every spec accepted (from the query or from the body) is in the documented ranges,
 *     and round-trips: its canonical JSON parses back to the same spec (doubles bit for
 *     bit) and to the same text, and setting each canonical leaf through job_spec_set
 *     gives the same spec again (the three ways in agree). */
#include "jobs/job_spec.h"
#include "jobs/job_store.h"
#include "svc_query.h"
#include "svc_route.h"
#include "svc_ui.h"

#include <errno.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define N_LINES 6

static void fail(const char *what, const char *detail) {
    fprintf(stderr, "fuzz_request: %s\n  %s\n", what, detail ? detail : "");
    abort(); /* a crash is what the fuzzer reports */
}

static void must(bool cond, const char *what, const char *detail) {
    if (!cond) {
        fail(what, detail);
    }
}

static char *dup_bytes(const uint8_t *p, size_t n) {
    char *s = malloc(n + 1);
    if (!s) {
        abort();
    }
    memcpy(s, p, n);
    s[n] = '\0'; /* an embedded NUL cuts the field, as for MHD's C strings */
    return s;
}

/* ---- svc_unescape ---- */

static int ref_hex(char c) {
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

/* The contract of svc_query.h, written again: into out (as large as s). */
static void ref_unescape(const char *s, char *out) {
    size_t o = 0;
    for (size_t i = 0; s[i];) {
        if (s[i] == '%' && ref_hex(s[i + 1]) >= 0 && ref_hex(s[i + 2]) >= 0 &&
            !(s[i + 1] == '0' && s[i + 2] == '0')) {
            out[o++] = (char)(ref_hex(s[i + 1]) * 16 + ref_hex(s[i + 2]));
            i += 3;
        } else {
            out[o++] = s[i++];
        }
    }
    out[o] = '\0';
}

/* Decodes s in place with svc_unescape, checked against the reference. */
static void unescape_checked(char *s) {
    size_t n = strlen(s);
    char *want = malloc(n + 1);
    if (!want) {
        abort();
    }
    ref_unescape(s, want);
    size_t got = svc_unescape(s);
    must(got <= n, "svc_unescape grew the text", s);
    must(got == strlen(s), "svc_unescape put a NUL in the text or miscounted", want);
    must(strcmp(s, want) == 0, "svc_unescape differs from the reference", want);
    free(want);
}

/* ---- the router ---- */

typedef struct expect_route {
    svc_route_id id;
    const char *allow;
} expect_route;

static bool all_hex16(const char *s, size_t n) {
    if (n != JOB_ID_LEN) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        if (!((s[i] >= '0' && s[i] <= '9') || (s[i] >= 'a' && s[i] <= 'f'))) {
            return false;
        }
    }
    return true;
}

static bool is_artifact(const char *s) {
    size_t n = strlen(s);
    if (n == 0 || n > 63 || s[0] == '.') {
        return false;
    }
    return strspn(s, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") == n;
}

static bool is_scene_id(const char *s) {
    return strlen(s) == 64 && strspn(s, "0123456789abcdef") == 64;
}

/* An independent reading of the OpenAPI paths, segment by segment. */
/* A dashboard file: an embedded page (the generated table) or one of the two library
 * files; nothing else under /ui/. */
static bool is_ui_file(const char *s) {
    if (s[0] == '\0' || strcmp(s, "lib/dygraph.min.js") == 0 ||
        strcmp(s, "lib/dygraph.min.css") == 0) {
        return true;
    }
    for (size_t i = 0; i < svc_ui_n_files; i++) {
        if (strcmp(svc_ui_files[i].name, s) == 0) {
            return true;
        }
    }
    return false;
}

static expect_route ref_route(const char *path) {
    static const struct {
        const char *path;
        svc_route_id id;
        const char *allow;
    } fixed[] = {
        {"/healthz", SVC_ROUTE_HEALTHZ, "GET, HEAD"},
        {"/readyz", SVC_ROUTE_READYZ, "GET, HEAD"},
        {"/metrics", SVC_ROUTE_METRICS, "GET, HEAD"},
        {"/v1/openapi.yaml", SVC_ROUTE_OPENAPI, "GET, HEAD"},
        {"/v1/scenes", SVC_ROUTE_SCENES, "POST"},
        {"/v1/jobs", SVC_ROUTE_JOBS, "GET, HEAD, POST"},
        {"/v1/batches", SVC_ROUTE_BATCHES, "POST"},
    };
    expect_route none = {SVC_ROUTE_NONE, NULL};
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++) {
        if (strcmp(path, fixed[i].path) == 0) {
            expect_route r = {fixed[i].id, fixed[i].allow};
            return r;
        }
    }
    const char *rest;
    bool batch = false;
    if (strcmp(path, "/ui") == 0 || (strncmp(path, "/ui/", 4) == 0 && is_ui_file(path + 4))) {
        expect_route r = {SVC_ROUTE_UI, "GET, HEAD"};
        return r;
    }
    if (strncmp(path, "/v1/scenes/", 11) == 0) {
        expect_route r = {SVC_ROUTE_SCENE, "GET, HEAD"};
        return is_scene_id(path + 11) ? r : none;
    } else if (strncmp(path, "/v1/jobs/", 9) == 0) {
        rest = path + 9;
    } else if (strncmp(path, "/v1/batches/", 12) == 0) {
        rest = path + 12;
        batch = true;
    } else {
        return none;
    }
    size_t n = strcspn(rest, "/");
    if (!all_hex16(rest, n)) {
        return none;
    }
    const char *tail = rest + n;
    expect_route r = {SVC_ROUTE_NONE, "GET, HEAD"};
    if (tail[0] == '\0') {
        r.id = batch ? SVC_ROUTE_BATCH : SVC_ROUTE_JOB;
        r.allow = batch ? "GET, HEAD" : "GET, HEAD, DELETE";
    } else if (strcmp(tail, "/report") == 0) {
        r.id = batch ? SVC_ROUTE_BATCH_REPORT : SVC_ROUTE_JOB_REPORT;
    } else if (!batch && strcmp(tail, "/events") == 0) {
        r.id = SVC_ROUTE_JOB_EVENTS;
    } else if (!batch && strncmp(tail, "/artifacts/", 11) == 0 && is_artifact(tail + 11)) {
        r.id = SVC_ROUTE_JOB_ARTIFACT;
    } else {
        return none;
    }
    return r;
}

/* The path a route stands for; "" for none. */
static void route_path(const svc_route *r, char *buf, size_t size) {
    const char *fixed = NULL;
    switch (r->id) {
        case SVC_ROUTE_NONE:
            fixed = "";
            break;
        case SVC_ROUTE_HEALTHZ:
            fixed = "/healthz";
            break;
        case SVC_ROUTE_READYZ:
            fixed = "/readyz";
            break;
        case SVC_ROUTE_METRICS:
            fixed = "/metrics";
            break;
        case SVC_ROUTE_OPENAPI:
            fixed = "/v1/openapi.yaml";
            break;
        case SVC_ROUTE_SCENES:
            fixed = "/v1/scenes";
            break;
        case SVC_ROUTE_JOBS:
            fixed = "/v1/jobs";
            break;
        case SVC_ROUTE_BATCHES:
            fixed = "/v1/batches";
            break;
        case SVC_ROUTE_SCENE:
            (void)snprintf(buf, size, "/v1/scenes/%s", r->scene_id);
            return;
        case SVC_ROUTE_JOB:
            (void)snprintf(buf, size, "/v1/jobs/%s", r->job_id);
            return;
        case SVC_ROUTE_JOB_REPORT:
            (void)snprintf(buf, size, "/v1/jobs/%s/report", r->job_id);
            return;
        case SVC_ROUTE_JOB_EVENTS:
            (void)snprintf(buf, size, "/v1/jobs/%s/events", r->job_id);
            return;
        case SVC_ROUTE_JOB_ARTIFACT:
            (void)snprintf(buf, size, "/v1/jobs/%s/artifacts/%s", r->job_id, r->artifact);
            return;
        case SVC_ROUTE_BATCH:
            (void)snprintf(buf, size, "/v1/batches/%s", r->job_id);
            return;
        case SVC_ROUTE_BATCH_REPORT:
            (void)snprintf(buf, size, "/v1/batches/%s/report", r->job_id);
            return;
        case SVC_ROUTE_UI:
            (void)snprintf(buf, size, "%s", r->ui_path);
            return;
    }
    if (!fixed) {
        fail("svc_route_match returned an unknown route id", NULL);
    }
    (void)snprintf(buf, size, "%s", fixed);
}

static void check_route(const char *method, const char *path) {
    svc_route r;
    svc_route_match(method, path, &r);
    svc_method m = SVC_METHOD_OTHER;
    static const char *const names[] = {"GET", "HEAD", "POST", "DELETE"};
    for (int i = 0; i < 4; i++) {
        if (strcmp(method, names[i]) == 0) {
            m = (svc_method)i;
        }
    }
    must(r.method == m && svc_method_parse(method) == m, "wrong method", method);
    expect_route want = ref_route(path);
    must(r.id == want.id, "svc_route_match differs from the reference matcher", path);
    if (r.id == SVC_ROUTE_NONE) {
        must(r.allow == NULL && !r.method_allowed, "no route, but an allow list", path);
    } else {
        char back[256];
        route_path(&r, back, sizeof back);
        must(strcmp(back, path) == 0, "the route does not print back to its path", back);
        must(r.allow != NULL && strcmp(r.allow, want.allow) == 0, "wrong allow list", path);
        bool allowed = m != SVC_METHOD_OTHER &&
                       strstr(want.allow, m == SVC_METHOD_HEAD ? "GET" : names[m]) != NULL;
        must(r.method_allowed == allowed, "wrong method_allowed", method);
    }
    bool has_job_id = r.id == SVC_ROUTE_JOB || r.id == SVC_ROUTE_JOB_REPORT ||
                      r.id == SVC_ROUTE_JOB_EVENTS || r.id == SVC_ROUTE_JOB_ARTIFACT ||
                      r.id == SVC_ROUTE_BATCH || r.id == SVC_ROUTE_BATCH_REPORT;
    /* A valid id followed by an unknown tail leaves job_id set on no route: harmless. */
    must(!has_job_id || job_id_is_valid(r.job_id), "a job route without a valid id", path);
    must((r.id == SVC_ROUTE_JOB_ARTIFACT) == svc_artifact_name_is_valid(r.artifact),
         "artifact name set on the wrong routes", path);
    must((r.id == SVC_ROUTE_SCENE) == job_spec_scene_is_id(r.scene_id),
         "scene id set on the wrong routes", path);
    must(svc_route_is_public(r.id) == (r.id == SVC_ROUTE_HEALTHZ || r.id == SVC_ROUTE_READYZ),
         "a route other than /healthz and /readyz is public", path);
    bool body = r.method_allowed && m == SVC_METHOD_POST &&
                (r.id == SVC_ROUTE_SCENES || r.id == SVC_ROUTE_JOBS || r.id == SVC_ROUTE_BATCHES);
    must(svc_route_has_body(&r) == body, "svc_route_has_body is wrong", path);
}

/* ---- header and number parsers ---- */

static bool ref_parse_uint(const char *s, uint64_t lo, uint64_t hi, uint64_t *out) {
    size_t n = strlen(s);
    if (n == 0 || n > 19 || strspn(s, "0123456789") != n) {
        return false; /* more than 19 characters: refused, as documented in svc_query.c */
    }
    errno = 0;
    unsigned long long v = strtoull(s, NULL, 10);
    if (errno != 0 || v < lo || v > hi) {
        return false;
    }
    *out = v;
    return true;
}

static void check_uint(const char *s) {
    static const uint64_t ranges[][2] = {{0, 30}, {1, 1000}, {0, UINT64_MAX}};
    for (size_t i = 0; i < sizeof ranges / sizeof ranges[0]; i++) {
        uint64_t got = 12345, want = 67890;
        bool ok = svc_parse_uint(s, ranges[i][0], ranges[i][1], &got);
        bool ref = ref_parse_uint(s, ranges[i][0], ranges[i][1], &want);
        must(ok == ref && (!ok || got == want), "svc_parse_uint differs from strtoull", s);
    }
}

static char *lower_copy(const char *s) {
    size_t n = strlen(s);
    char *d = dup_bytes((const uint8_t *)s, n);
    for (size_t i = 0; i < n; i++) {
        if (d[i] >= 'A' && d[i] <= 'Z') {
            d[i] = (char)(d[i] - 'A' + 'a');
        }
    }
    return d;
}

static void check_media(const char *ct) {
    svc_media m = svc_media_parse(ct);
    char *low = lower_copy(ct);
    size_t n = strlen(ct);
    char *with_param = malloc(n + 32);
    if (!with_param) {
        abort();
    }
    (void)snprintf(with_param, n + 32, "%s; charset=utf-8", ct);
    must(svc_media_parse(low) == m, "svc_media_parse depends on case", ct);
    must(svc_media_parse(with_param) == m, "svc_media_parse depends on parameters", ct);
    const char *t = low + strspn(low, " \t");
    size_t tn = strcspn(t, "; \t");
    static const struct {
        const char *name;
        svc_media media;
    } table[] = {
        {"application/json", SVC_MEDIA_JSON},   {"text/x-povray", SVC_MEDIA_POV},
        {"application/x-tar", SVC_MEDIA_TAR},   {"application/gzip", SVC_MEDIA_GZIP},
        {"application/x-gzip", SVC_MEDIA_GZIP}, {"application/tar+gzip", SVC_MEDIA_GZIP},
    };
    svc_media want = tn == 0 ? SVC_MEDIA_NONE : SVC_MEDIA_OTHER;
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        if (strlen(table[i].name) == tn && strncmp(t, table[i].name, tn) == 0) {
            want = table[i].media;
        }
    }
    must(m == want, "svc_media_parse names the wrong media type", ct);
    free(with_param);
    free(low);
}

static void check_etag(const char *inm) {
    int64_t v = svc_etag_version(inm);
    must(v >= -1, "svc_etag_version below -1", inm);
    if (v >= 0) {
        must(svc_etag_matches(inm, v), "If-None-Match does not match its own version", inm);
    }
    const char *p = inm + strspn(inm, " ");
    if (p[0] == '*') {
        must(svc_etag_matches(inm, 3) && svc_etag_matches(inm, 0), "'*' does not match", inm);
    }
    int64_t u = v >= 0 && v < INT64_MAX ? v : 7;
    char tags[96];
    (void)snprintf(tags, sizeof tags, "\"x\", W/\"%" PRId64 "\"", u);
    must(svc_etag_matches(tags, u) && !svc_etag_matches(tags, u + 1) &&
             svc_etag_version(tags) == -1,
         "a weak tag in a list is misread", tags);
    (void)snprintf(tags, sizeof tags, "\"%" PRId64 "\"", u);
    must(svc_etag_version(tags) == u, "a strong tag is misread", tags);
}

static void check_accept(const char *accept) {
    char *low = lower_copy(accept);
    bool want = strstr(low, "text/event-stream") != NULL;
    must(svc_accepts_event_stream(accept) == want, "svc_accepts_event_stream is wrong", accept);
    free(low);
}

static void check_copy(const char *s, size_t size) {
    char dst[64];
    memset(dst, 'Z', sizeof dst);
    svc_copy(dst, size, s);
    size_t n = strlen(s) < size - 1 ? strlen(s) : size - 1;
    must(dst[n] == '\0' && memcmp(dst, s, n) == 0, "svc_copy is not a cut copy", s);
    must(size == sizeof dst || dst[size] == 'Z', "svc_copy wrote past its size", s);
}

/* ?state= of GET /v1/jobs: exactly the names job_state_name spells. */
static void check_state(const char *text) {
    job_state st = JOB_STATE_QUEUED;
    bool ok = job_state_parse(text, &st, NULL) == BO_OK;
    must(!ok || strcmp(job_state_name(st), text) == 0, "job_state_parse accepts another spelling",
         text);
}

/* ---- job specs ---- */

static bool dbl_same(double a, double b) {
    return memcmp(&a, &b, sizeof a) == 0;
}

/* Field by field (a struct compare would see bytes after the scene's NUL). */
static bool spec_same(const job_spec *a, const job_spec *b) {
    return strcmp(a->scene, b->scene) == 0 && a->builder == b->builder && a->bins == b->bins &&
           dbl_same(a->cost.ct, b->cost.ct) && dbl_same(a->cost.ci, b->cost.ci) &&
           a->optimize == b->optimize && a->select == b->select &&
           dbl_same(a->batch_fraction, b->batch_fraction) && a->converge == b->converge &&
           a->seed == b->seed && a->collapse == b->collapse && a->max_leaf == b->max_leaf &&
           dbl_same(a->time_limit, b->time_limit) && a->max_batches == b->max_batches &&
           dbl_same(a->target_cost, b->target_cost) && dbl_same(a->wall_seconds, b->wall_seconds) &&
           a->width == b->width && a->height == b->height && a->threads == b->threads &&
           a->reference_povray == b->reference_povray && a->priority == b->priority &&
           a->objective == b->objective && a->intersect_povray == b->intersect_povray &&
           a->artifact_bvh == b->artifact_bvh;
}

static bool finite_nonneg(double d) {
    return isfinite(d) && d >= 0;
}

/* The ranges job_spec.h documents (scene "" allowed: the query form has none). */
static void check_ranges(const job_spec *s, const char *where) {
    bvh_builder b;
    bvh_select_measure m;
    const char *bn = bvh_builder_name(s->builder), *mn = bvh_select_measure_name(s->select);
    must(s->scene[0] == '\0' || job_spec_scene_name_is_valid(s->scene), "bad scene", where);
    must(bn && bvh_builder_parse(bn, &b) && b == s->builder, "bad builder", where);
    must(mn && bvh_select_measure_parse(mn, &m) && m == s->select, "bad select", where);
    must(s->bins >= 2 && s->bins <= 256, "bins out of range", where);
    must(isfinite(s->cost.ct) && s->cost.ct > 0 && isfinite(s->cost.ci) && s->cost.ci > 0,
         "cost constants out of range", where);
    must(s->batch_fraction > 0 && s->batch_fraction <= 1, "batch out of range", where);
    must(s->max_leaf >= 1 && s->max_leaf <= 64, "max_leaf out of range", where);
    must(finite_nonneg(s->time_limit) && finite_nonneg(s->target_cost) &&
             finite_nonneg(s->wall_seconds),
         "a limit is negative or not finite", where);
    must(s->width >= 1 && s->width <= 16384 && s->height >= 1 && s->height <= 16384,
         "image size out of range", where);
    must(s->priority >= 0 && s->priority <= 100, "priority out of range", where);
}

/* The query text of one canonical JSON leaf. */
static void leaf_text(json_t *v, char *buf, size_t size) {
    if (json_is_string(v)) {
        (void)snprintf(buf, size, "%s", json_string_value(v));
    } else if (json_is_boolean(v)) {
        (void)snprintf(buf, size, "%s", json_is_true(v) ? "true" : "false");
    } else if (json_is_integer(v)) {
        (void)snprintf(buf, size, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
    } else if (json_is_real(v)) {
        (void)snprintf(buf, size, "%.17g", json_real_value(v));
    } else {
        fail("canonical JSON holds a leaf that is not a string, boolean or number", NULL);
    }
}

static void set_leaf(job_spec *spec, const char *key, json_t *v, const char *text) {
    char value[128];
    leaf_text(v, value, sizeof value);
    bo_error err;
    bo_error_clear(&err);
    if (job_spec_set(spec, key, value, &err) != BO_OK) {
        char detail[1024];
        (void)snprintf(detail, sizeof detail, "%s=%s refused (%s) in %s", key, value, err.message,
                       text);
        fail("the query form refuses a leaf of the canonical JSON", detail);
    }
}

/* Every leaf of the canonical text, set through job_spec_set over the defaults. */
static void check_query_form(const job_spec *spec, const char *text) {
    json_error_t jerr;
    json_t *root = json_loads(text, 0, &jerr);
    must(root != NULL && json_is_object(root), "canonical JSON is not an object", text);
    job_spec q;
    job_spec_defaults(&q);
    const char *key;
    json_t *value;
    json_object_foreach(root, key, value) {
        if (json_is_object(value)) {
            const char *k2;
            json_t *v2;
            json_object_foreach(value, k2, v2) {
                set_leaf(&q, k2, v2, text);
            }
        } else {
            set_leaf(&q, key, value, text);
        }
    }
    json_decref(root);
    must(spec_same(&q, spec), "the query form of the canonical JSON gives another spec", text);
}

/* An accepted spec: in range, and its canonical form round-trips every way. */
static void check_accepted(const job_spec *in, const char *where) {
    job_spec spec = *in;
    check_ranges(&spec, where);
    if (spec.scene[0] == '\0') {
        (void)snprintf(spec.scene, sizeof spec.scene, "fuzz"); /* to_json needs a scene */
    }
    char *text = job_spec_to_json(&spec);
    must(text != NULL, "job_spec_to_json failed", where);
    job_spec back;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_spec_from_json(text, strlen(text), &back, &err);
    if (st != BO_OK) {
        char detail[1024];
        (void)snprintf(detail, sizeof detail, "%s: %s", text, err.message);
        fail("the canonical JSON of an accepted spec is refused", detail);
    }
    must(spec_same(&spec, &back), "the canonical JSON parses to another spec", text);
    char *again = job_spec_to_json(&back);
    must(again != NULL && strcmp(again, text) == 0, "the canonical JSON is not a fixed point",
         text);
    check_query_form(&spec, text);
    free(again);
    free(text);
}

/* One key=value of the query, as MHD hands it to the daemon. */
static void query_pair(job_spec *spec, char *pair) {
    for (char *p = pair; *p; p++) {
        if (*p == '+') {
            *p = ' ';
        }
    }
    char *eq = strchr(pair, '=');
    char *value = NULL;
    if (eq) {
        *eq = '\0';
        value = eq + 1;
        unescape_checked(value);
        check_uint(value);
    }
    unescape_checked(pair);
    if (value && strcmp(pair, "state") == 0) {
        check_state(value);
    }
    job_spec before;
    memcpy(&before, spec, sizeof before); /* padding too: the compare below is bytewise */
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_spec_set(spec, pair, value ? value : "", &err);
    if (st == BO_OK) {
        must(err.status == BO_OK, "job_spec_set succeeded with an error set", pair);
        return;
    }
    must(st == BO_ERR_INVALID_ARG && err.status == st, "job_spec_set: wrong status", pair);
    must(memcmp(&before, spec, sizeof before) == 0, "a refused setting changed the spec", pair);
    char key64[65];
    (void)snprintf(key64, sizeof key64, "%s", pair);
    must(strstr(err.message, key64) != NULL, "the error does not name the key", err.message);
}

static void check_query(char *query) {
    job_spec spec;
    job_spec_defaults(&spec);
    for (char *p = query;;) {
        char *amp = strchr(p, '&');
        if (amp) {
            *amp = '\0';
        }
        query_pair(&spec, p);
        if (!amp) {
            break;
        }
        p = amp + 1;
    }
    check_accepted(&spec, "query");
}

static void check_body(const uint8_t *body, size_t len) {
    job_spec spec;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_spec_from_json((const char *)body, len, &spec, &err);
    json_error_t jerr;
    json_t *doc = json_loadb((const char *)body, len, JSON_REJECT_DUPLICATES, &jerr);
    json_decref(doc);
    must((st == BO_ERR_PARSE) == (doc == NULL), "PARSE is not 'jansson refuses the text'",
         err.message);
    if (st == BO_OK) {
        must(err.status == BO_OK && spec.scene[0] != '\0', "accepted without a scene", NULL);
        check_accepted(&spec, "body");
    } else {
        must(st == BO_ERR_PARSE || st == BO_ERR_INVALID_ARG, "job_spec_from_json: wrong status",
             err.message);
        must(err.status == st && err.message[0] != '\0', "an error without a message", NULL);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    char *line[N_LINES] = {NULL};
    size_t at = 0;
    for (int i = 0; i < N_LINES && at < size; i++) {
        const uint8_t *nl = memchr(data + at, '\n', size - at);
        size_t n = nl ? (size_t)(nl - (data + at)) : size - at;
        line[i] = dup_bytes(data + at, n);
        at += n + (nl != NULL);
    }
    const char *method = line[0] ? line[0] : "";
    if (line[1]) {
        unescape_checked(line[1]);
        check_route(method, line[1]);
        check_copy(line[1], 1 + (size_t)(size % 64));
    }
    if (line[2]) {
        check_query(line[2]);
    }
    check_media(line[3] ? line[3] : "");
    must(svc_media_parse(NULL) == SVC_MEDIA_NONE, "no Content-Type is not NONE", NULL);
    if (line[4]) {
        check_etag(line[4]);
    }
    must(!svc_etag_matches(NULL, 1) && svc_etag_version(NULL) == -1, "no If-None-Match", NULL);
    if (line[5]) {
        check_accept(line[5]);
    }
    check_body(data + at, size - at);
    for (int i = 0; i < N_LINES; i++) {
        free(line[i]);
    }
    return 0;
}
