/* bo_status -> HTTP. One row per status, so a new status code cannot silently fall
 * into a blanket 500 (the test walks every status). */
#include "service/svc_status.h"

static const svc_http_status table[BO_STATUS_COUNT] = {
    [BO_OK] = {200, "OK", "ok"},
    [BO_ERR_INVALID_ARG] = {400, "Bad Request", "invalid-request"},
    [BO_ERR_NOMEM] = {503, "Service Unavailable", "out-of-memory"},
    [BO_ERR_IO] = {500, "Internal Server Error", "storage-error"},
    /* The request was well formed but its scene is not: the body carries
     * file:line:column. */
    [BO_ERR_PARSE] = {422, "Unprocessable Content", "scene-parse-error"},
    [BO_ERR_LIMIT] = {413, "Content Too Large", "limit-exceeded"},
    [BO_ERR_NOT_FOUND] = {404, "Not Found", "not-found"},
    [BO_ERR_CONFLICT] = {409, "Conflict", "state-conflict"},
    [BO_ERR_CANCELLED] = {409, "Conflict", "cancelled"},
    [BO_ERR_EXTERNAL] = {502, "Bad Gateway", "external-program-failed"},
    [BO_ERR_INTERNAL] = {500, "Internal Server Error", "internal-error"},
};

svc_http_status svc_status_http(bo_status status) {
    if ((unsigned)status >= BO_STATUS_COUNT || table[status].code == 0) {
        svc_http_status unknown = {500, "Internal Server Error", "internal-error"};
        return unknown;
    }
    return table[status];
}
