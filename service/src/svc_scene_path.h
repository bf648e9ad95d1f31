/* svc_scene_path: where the scene of a spec lives. An uploaded scene id resolves through
 * the scene store; a bundled name resolves to BUNDLED/<name>.pov (or, for the bundled
 * meshes, BUNDLED/<name>.obj.gz). Used at submission (422 when missing) and again by the
 * worker (the scene may have been removed meanwhile). */
#ifndef SERVICE_SVC_SCENE_PATH_H
#define SERVICE_SVC_SCENE_PATH_H

#include "core/status.h"

#include <stddef.h>

/* BO_ERR_NOT_FOUND (naming the scene) when neither exists; BO_ERR_INVALID_ARG for a
 * malformed scene text. */
bo_status svc_scene_resolve(const char *scenes_root, const char *bundled_dir, const char *scene,
                            char *buf, size_t size, bo_error *err);

#endif
