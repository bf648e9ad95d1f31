/* Problem details. The error list mirrors bo_error's location so a client can point at
 * file:line:column without parsing the message. */
#include "svc_problem.h"

#include "svc_query.h"

#include <stdio.h>
#include <string.h>

typedef struct reason_row {
    unsigned code;
    const char *text;
} reason_row;

static const reason_row reasons[] = {
    {200, "OK"},
    {201, "Created"},
    {202, "Accepted"},
    {304, "Not Modified"},
    {400, "Bad Request"},
    {401, "Unauthorized"},
    {403, "Forbidden"},
    {404, "Not Found"},
    {405, "Method Not Allowed"},
    {406, "Not Acceptable"},
    {409, "Conflict"},
    {413, "Content Too Large"},
    {415, "Unsupported Media Type"},
    {422, "Unprocessable Content"},
    {429, "Too Many Requests"},
    {500, "Internal Server Error"},
    {502, "Bad Gateway"},
    {503, "Service Unavailable"},
};

const char *svc_http_reason(unsigned status) {
    for (size_t i = 0; i < sizeof reasons / sizeof reasons[0]; i++) {
        if (reasons[i].code == status) {
            return reasons[i].text;
        }
    }
    return "Error";
}

json_t *svc_problem_new(unsigned status, const char *slug, const char *detail, const char *instance,
                        const char *request_id) {
    char type[128];
    int n = snprintf(type, sizeof type, "%s%s", SVC_PROBLEM_TYPE_PREFIX, slug);
    if (n < 0 || (size_t)n >= sizeof type) {
        svc_copy(type, sizeof type, SVC_PROBLEM_TYPE_PREFIX "internal-error");
    }
    json_t *p = json_object();
    if (p == NULL) {
        return NULL;
    }
    int rc = json_object_set_new(p, "type", json_string(type));
    rc |= json_object_set_new(p, "title", json_string(svc_http_reason(status)));
    rc |= json_object_set_new(p, "status", json_integer(status));
    if (detail != NULL) {
        /* json_string refuses invalid UTF-8; a message quoting bytes of a scene may
         * hold some, and the problem must still be sent. */
        json_t *d = json_string(detail);
        rc |= json_object_set_new(p, "detail", d ? d : json_string("(detail not UTF-8)"));
    }
    if (instance != NULL) {
        json_t *i = json_string(instance);
        rc |= json_object_set_new(p, "instance", i ? i : json_string("?"));
    }
    if (request_id != NULL) {
        rc |= json_object_set_new(p, "request_id", json_string(request_id));
    }
    if (rc != 0) {
        json_decref(p);
        return NULL;
    }
    return p;
}

json_t *svc_problem_errors(const bo_error *err) {
    json_t *arr = json_array();
    if (arr == NULL || err == NULL || err->line == 0) {
        return arr;
    }
    json_t *e = json_object();
    json_t *msg = json_string(err->message);
    json_t *file = json_string(err->file);
    if (e == NULL || json_array_append_new(arr, e) != 0) {
        json_decref(msg);
        json_decref(file);
        json_decref(arr);
        return NULL;
    }
    int rc = json_object_set_new(e, "file", file ? file : json_string("?"));
    rc |= json_object_set_new(e, "line", json_integer(err->line));
    rc |= json_object_set_new(e, "column", json_integer(err->column));
    rc |= json_object_set_new(e, "message", msg ? msg : json_string("(message not UTF-8)"));
    if (rc != 0) {
        json_decref(arr);
        return NULL;
    }
    return arr;
}

int svc_problem_add_location(json_t *problem, const bo_error *err) {
    if (err == NULL || err->line == 0) {
        return 0;
    }
    json_t *arr = svc_problem_errors(err);
    if (arr == NULL) {
        return -1;
    }
    return json_object_set_new(problem, "errors", arr);
}
