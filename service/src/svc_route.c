/* The route table: a handful of fixed paths plus /v1/jobs/{id}[/...]. Segments are
 * compared whole, so "/v1/jobs/../x" or a trailing slash match nothing. */
#include "svc_route.h"

#include "jobs/job_spec.h"
#include "svc_query.h"
#include "svc_ui.h"

#include <string.h>

svc_method svc_method_parse(const char *method) {
    if (strcmp(method, "GET") == 0) {
        return SVC_METHOD_GET;
    }
    if (strcmp(method, "HEAD") == 0) {
        return SVC_METHOD_HEAD;
    }
    if (strcmp(method, "POST") == 0) {
        return SVC_METHOD_POST;
    }
    if (strcmp(method, "DELETE") == 0) {
        return SVC_METHOD_DELETE;
    }
    return SVC_METHOD_OTHER;
}

bool svc_artifact_name_is_valid(const char *name) {
    size_t n = strlen(name);
    if (n == 0 || n >= SVC_ARTIFACT_NAME_SIZE || name[0] == '.') {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        char c = name[i];
        bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                  c == '.' || c == '_' || c == '-';
        if (!ok) {
            return false;
        }
    }
    return true;
}

bool svc_route_is_public(svc_route_id id) {
    return id == SVC_ROUTE_HEALTHZ || id == SVC_ROUTE_READYZ;
}

bool svc_route_has_body(const svc_route *route) {
    return route->method_allowed && route->method == SVC_METHOD_POST &&
           (route->id == SVC_ROUTE_SCENES || route->id == SVC_ROUTE_JOBS ||
            route->id == SVC_ROUTE_BATCHES);
}

static const char allow_get[] = "GET, HEAD";
static const char allow_post[] = "POST";
static const char allow_get_post[] = "GET, HEAD, POST";
static const char allow_get_delete[] = "GET, HEAD, DELETE";

static void set_allow(svc_route *out, const char *allow) {
    out->allow = allow;
    switch (out->method) {
        case SVC_METHOD_GET:
        case SVC_METHOD_HEAD:
            out->method_allowed = strstr(allow, "GET") != NULL;
            break;
        case SVC_METHOD_POST:
            out->method_allowed = strstr(allow, "POST") != NULL;
            break;
        case SVC_METHOD_DELETE:
            out->method_allowed = strstr(allow, "DELETE") != NULL;
            break;
        case SVC_METHOD_OTHER:
            out->method_allowed = false;
            break;
    }
}

/* Copies the segment starting at s (up to '/' or the end) into buf; returns the
 * length, or -1 when it does not fit. */
static int take_segment(const char *s, char *buf, size_t size) {
    size_t n = strcspn(s, "/");
    if (n >= size) {
        return -1;
    }
    memcpy(buf, s, n);
    buf[n] = '\0';
    return (int)n;
}

/* The part of the path after "/v1/jobs/". */
static void match_job(const char *rest, svc_route *out) {
    char id[JOB_ID_SIZE + 1];
    int n = take_segment(rest, id, sizeof id);
    if (n < 0 || !job_id_is_valid(id)) {
        return;
    }
    svc_copy(out->job_id, sizeof out->job_id, id);
    const char *tail = rest + n;
    if (tail[0] == '\0') {
        out->id = SVC_ROUTE_JOB;
        set_allow(out, allow_get_delete);
    } else if (strcmp(tail, "/report") == 0) {
        out->id = SVC_ROUTE_JOB_REPORT;
        set_allow(out, allow_get);
    } else if (strcmp(tail, "/events") == 0) {
        out->id = SVC_ROUTE_JOB_EVENTS;
        set_allow(out, allow_get);
    } else if (strncmp(tail, "/artifacts/", 11) == 0) {
        const char *name = tail + 11;
        if (strchr(name, '/') == NULL && svc_artifact_name_is_valid(name)) {
            svc_copy(out->artifact, sizeof out->artifact, name);
            out->id = SVC_ROUTE_JOB_ARTIFACT;
            set_allow(out, allow_get);
        }
    }
}

/* The part of the path after "/v1/batches/". */
static void match_batch(const char *rest, svc_route *out) {
    char id[JOB_ID_SIZE + 1];
    int n = take_segment(rest, id, sizeof id);
    if (n < 0 || !job_id_is_valid(id)) {
        return;
    }
    svc_copy(out->job_id, sizeof out->job_id, id);
    if (rest[n] == '\0') {
        out->id = SVC_ROUTE_BATCH;
        set_allow(out, allow_get);
    } else if (strcmp(rest + n, "/report") == 0) {
        out->id = SVC_ROUTE_BATCH_REPORT;
        set_allow(out, allow_get);
    }
}

void svc_route_match(const char *method, const char *path, svc_route *out) {
    memset(out, 0, sizeof *out);
    out->id = SVC_ROUTE_NONE;
    out->method = svc_method_parse(method);
    static const struct {
        const char *path;
        svc_route_id id;
        const char *allow;
    } fixed[] = {
        {"/healthz", SVC_ROUTE_HEALTHZ, allow_get},
        {"/readyz", SVC_ROUTE_READYZ, allow_get},
        {"/metrics", SVC_ROUTE_METRICS, allow_get},
        {"/v1/openapi.yaml", SVC_ROUTE_OPENAPI, allow_get},
        {"/v1/scenes", SVC_ROUTE_SCENES, allow_post},
        {"/v1/jobs", SVC_ROUTE_JOBS, allow_get_post},
        {"/v1/batches", SVC_ROUTE_BATCHES, allow_post},
    };
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++) {
        if (strcmp(path, fixed[i].path) == 0) {
            out->id = fixed[i].id;
            set_allow(out, fixed[i].allow);
            return;
        }
    }
    if (strncmp(path, "/v1/jobs/", 9) == 0) {
        match_job(path + 9, out);
    } else if (strncmp(path, "/v1/batches/", 12) == 0) {
        match_batch(path + 12, out);
    } else if (strcmp(path, "/ui") == 0 ||
               (strncmp(path, "/ui/", 4) == 0 && strlen(path) < sizeof out->ui_path &&
                svc_ui_path_is_known(path + 4))) {
        svc_copy(out->ui_path, sizeof out->ui_path, path);
        out->id = SVC_ROUTE_UI;
        set_allow(out, allow_get);
    } else if (strncmp(path, "/v1/scenes/", 11) == 0 && job_spec_scene_is_id(path + 11)) {
        svc_copy(out->scene_id, sizeof out->scene_id, path + 11);
        out->id = SVC_ROUTE_SCENE;
        set_allow(out, allow_get);
    }
}
