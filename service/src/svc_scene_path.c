/* Scene lookup for specs. */
#include "svc_scene_path.h"

#include "jobs/job_spec.h"
#include "jobs/scene_store.h"

#include <stdio.h>
#include <sys/stat.h>

static int is_file(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

bo_status svc_scene_resolve(const char *scenes_root, const char *bundled_dir, const char *scene,
                            char *buf, size_t size, bo_error *err) {
    if (job_spec_scene_is_id(scene)) {
        bo_error local;
        bo_error_clear(&local);
        bo_status st = scene_store_main_path(scenes_root, scene, buf, size, &local);
        if (st == BO_ERR_NOT_FOUND) {
            return bo_error_set(err, BO_ERR_NOT_FOUND, "scene %s: no uploaded scene with this id",
                                scene);
        }
        if (st != BO_OK) {
            return bo_error_set(err, st, "scene %s: %s", scene, local.message);
        }
        return BO_OK;
    }
    if (!job_spec_scene_name_is_valid(scene)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "scene: not a scene id or name: '%s'", scene);
    }
    static const char *const suffixes[] = {".pov", ".obj.gz"};
    for (size_t i = 0; i < sizeof suffixes / sizeof suffixes[0]; i++) {
        int n = snprintf(buf, size, "%s/%s%s", bundled_dir, scene, suffixes[i]);
        if (n >= 0 && (size_t)n < size && is_file(buf)) {
            return BO_OK;
        }
    }
    buf[0] = '\0';
    return bo_error_set(err, BO_ERR_NOT_FOUND, "scene '%s': no bundled scene of that name", scene);
}
