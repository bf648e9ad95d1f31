/* POST /v1/scenes: the streamed body (already in DATA/uploads) goes to the scene
 * store, which hashes, checks and extracts it. */
#define _XOPEN_SOURCE 700 /* realpath */
#include "svc_internal.h"
#include "svc_log.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Removes every "ROOT/" from text, and with it the name of the scene store's temporary
 * folder when one follows ("ROOT/.tmp-XXXXXX/a/b.pov" -> "a/b.pov"): a client sees paths
 * inside its upload only. */
static void strip_root(char *text, const char *root) {
    size_t n = strlen(root);
    if (n == 0) {
        return;
    }
    for (char *hit = strstr(text, root); hit != NULL; hit = strstr(hit, root)) {
        char *end = hit + n;
        if (*end == '/') {
            end++;
            if (strncmp(end, ".tmp-", 5) == 0) {
                char *slash = strchr(end, '/');
                end = slash != NULL ? slash + 1 : end + strcspn(end, " '\"");
            }
        }
        memmove(hit, end, strlen(end) + 1);
    }
}

static void strip_server_paths(bo_error *err, const svc_server *srv) {
    char real[PATH_MAX];
    if (realpath(srv->scenes_root, real) != NULL) {
        strip_root(err->message, real);
        strip_root(err->file, real);
    }
    const char *roots[] = {srv->scenes_root, srv->uploads_root};
    for (size_t i = 0; i < sizeof roots / sizeof roots[0]; i++) {
        strip_root(err->message, roots[i]);
        strip_root(err->file, roots[i]);
    }
}

bo_status svc_scene_store_body(svc_request *req, scene_store_info *info, bo_error *err) {
    if (req->body_fd < 0) {
        return bo_error_set(err, BO_ERR_INTERNAL, "no upload file");
    }
    /* Written data must be visible by path: close flushes nothing in user space (plain
     * write(2)), but the scene store opens the file anew. */
    if (close(req->body_fd) != 0) {
        req->body_fd = -1;
        return bo_error_set(err, BO_ERR_IO, "closing the upload failed");
    }
    req->body_fd = -1;
    if (req->body_bytes == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "the body is empty");
    }
    scene_upload_kind kind = req->media == SVC_MEDIA_POV ? SCENE_UPLOAD_POV : SCENE_UPLOAD_TAR;
    bo_status st = scene_store_put(req->srv->scenes_root, req->body_path, kind, NULL, info, err);
    if (st != BO_OK && err != NULL) {
        strip_server_paths(err, req->srv);
    }
    return st;
}

/* The status of a failed scene upload: unsafe or unusable content is 422, caps 413. */
enum MHD_Result svc_scenes__respond_failure(svc_request *req, bo_status st, const bo_error *err) {
    if (st == BO_ERR_INVALID_ARG || st == BO_ERR_PARSE) {
        return svc_respond_problem(req, 422, "invalid-scene", err->message, err);
    }
    if (st == BO_ERR_LIMIT) {
        return svc_respond_problem(req, 413, "limit-exceeded", err->message, NULL);
    }
    return svc_respond_error(req, st, err);
}

json_t *svc_scenes__info_json(const scene_store_info *info) {
    return json_pack("{s:s, s:i, s:I, s:s, s:b}", "scene_id", info->id, "files", (int)info->files,
                     "bytes", (json_int_t)info->bytes, "main_file", info->main_file, "existed",
                     info->existed);
}

enum MHD_Result svc_handle_post_scene(svc_request *req) {
    scene_store_info info;
    memset(&info, 0, sizeof info);
    bo_error err;
    bo_error_clear(&err);
    bo_status st = svc_scene_store_body(req, &info, &err);
    if (st != BO_OK) {
        return svc_scenes__respond_failure(req, st, &err);
    }
    svc_log("info", "scene_stored",
            json_pack("{s:s, s:s, s:b}", "request_id", req->id, "scene_id", info.id, "existed",
                      info.existed));
    unsigned status = info.existed ? 200 : 201;
    struct MHD_Response *resp = svc_response_json(svc_scenes__info_json(&info));
    if (resp != NULL) {
        char loc[128];
        (void)snprintf(loc, sizeof loc, "/v1/scenes/%s", info.id);
        (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_LOCATION, loc);
    }
    return svc_respond(req, status, resp);
}

enum MHD_Result svc_handle_get_scene(svc_request *req) {
    const char *root = req->srv->scenes_root;
    char path[SVC_FS_PATH_SIZE];
    bo_error err;
    bo_error_clear(&err);
    bo_status st = scene_store_main_path(root, req->route.scene_id, path, sizeof path, &err);
    if (st == BO_ERR_NOT_FOUND) {
        return svc_respond_problem(req, 404, "not-found", "no uploaded scene with this id", NULL);
    }
    if (st != BO_OK) {
        return svc_respond_error(req, st, &err);
    }
    /* The main file relative to the scene folder ROOT/<id>/. */
    size_t prefix = strlen(root) + 1 + SCENE_ID_LEN + 1;
    const char *main_file = strlen(path) > prefix ? path + prefix : path;
    return svc_respond_json(
        req, 200, json_pack("{s:s, s:s}", "scene_id", req->route.scene_id, "main_file", main_file));
}
