/* svc_scene_check: a job's scene is parsed when the job is submitted, under the service's
 * include rule (confined to the scene's own folder), so that a broken scene is answered
 * with 422 and never queued as a job that fails a moment later. A scene that parsed once
 * is remembered by its main file's path, size and modification time (uploads are
 * content-addressed and never change), so a batch of 200 jobs over one scene parses it
 * once. */
#ifndef SERVICE_SVC_SCENE_CHECK_H
#define SERVICE_SVC_SCENE_CHECK_H

#include "core/status.h"

#include <stddef.h>

typedef struct svc_scene_checks svc_scene_checks;

/* Remembers up to `slots` scenes that parsed (oldest forgotten first). */
bo_status svc_scene_checks_create(size_t slots, svc_scene_checks **out /* out */, bo_error *err);
void svc_scene_checks_destroy(svc_scene_checks *c); /* NULL-safe */

/* BO_OK when the scene at scene_path parses confined (a mesh file is not read: BO_OK).
 * BO_ERR_PARSE for a fault of the scene text (syntax, an #include missing or refused),
 * with err's file and message relative to the scene's folder; other failures keep their
 * status. Thread-safe; c NULL checks without remembering. */
bo_status svc_scene_check(svc_scene_checks *c, const char *scene_path, bo_error *err);

/* Rewrites err so that it names files relative to the folder of scene_path: a client
 * uploaded "scene.pov", not DATA/scenes/<id>/scene.pov. Both err->file and every
 * occurrence of the folder in the message are rewritten. */
void svc_scene_error_relativize(bo_error *err, const char *scene_path);

#endif
