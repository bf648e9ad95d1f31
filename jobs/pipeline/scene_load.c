/* Scene files for the jobs: .pov through the parser (and scene_flatten), meshes through
 * assimp. */
#include "scene_load.h"

#include "jobs/job_pipeline.h"

#include "scenes/mesh_import.h"

#include <ctype.h>
#include <string.h>

bool job__path_is_pov(const char *path) {
    size_t n = strlen(path);
    if (n < 4) {
        return false;
    }
    const char *ext = path + n - 4;
    return ext[0] == '.' && tolower((unsigned char)ext[1]) == 'p' &&
           tolower((unsigned char)ext[2]) == 'o' && tolower((unsigned char)ext[3]) == 'v';
}

bo_status job__scene_load(const char *path, const job__library_paths *lib, scene **out,
                          scene_warnings *warnings, bo_error *err) {
    scene_parse_options opt;
    scene_parse_options_defaults(&opt);
    if (lib) {
        opt.library_paths = lib->dirs;
        opt.n_library_paths = lib->n;
        opt.confined = lib->confined;
    }
    bo_error local;
    bo_error_clear(&local);
    bo_status st = scene_parse_file(path, &opt, out, warnings, &local);
    if (st == BO_OK) {
        return BO_OK;
    }
    if (local.file[0] != '\0' && local.line > 0) {
        bo_error_prefix(&local, "%s:%u:%u: ", local.file, local.line, local.column);
    }
    if (err && err->status == BO_OK) {
        *err = local; /* the first error wins: only a clear err takes it */
    }
    return st;
}

bool job__scene_error_is_scene_fault(const bo_error *err) {
    if (err->status == BO_ERR_PARSE) {
        return true;
    }
    bool positioned = err->file[0] != '\0' && err->line > 0;
    return positioned && (err->status == BO_ERR_NOT_FOUND || err->status == BO_ERR_INVALID_ARG ||
                          err->status == BO_ERR_IO || err->status == BO_ERR_LIMIT);
}

bo_status job__scene_load_mesh(const char *path, const job__library_paths *lib, mesh **out,
                               bo_error *err) {
    *out = NULL;
    if (!job__path_is_pov(path)) {
        return scene_mesh_import_file(path, NULL, out, err);
    }
    scene *s = NULL;
    bo_status st = job__scene_load(path, lib, &s, NULL, err);
    if (st == BO_OK) {
        st = scene_flatten(s, out, NULL, err);
        if (st != BO_OK) {
            bo_error_prefix(err, "%s: ", path);
        }
    }
    scene_destroy(s);
    return st;
}

bo_status job_pipeline_check_scene(const char *scene_path, bool confined, bo_error *err) {
    if (!job__path_is_pov(scene_path)) {
        return BO_OK;
    }
    job__library_paths lib = {.n = 0, .confined = confined};
    scene *s = NULL;
    bo_error local;
    bo_error_clear(&local);
    bo_status st = job__scene_load(scene_path, &lib, &s, NULL, &local);
    scene_destroy(s);
    if (st == BO_OK) {
        return BO_OK;
    }
    if (job__scene_error_is_scene_fault(&local)) {
        local.status = BO_ERR_PARSE;
        st = BO_ERR_PARSE;
    }
    if (err != NULL && err->status == BO_OK) {
        *err = local;
    }
    return st;
}
