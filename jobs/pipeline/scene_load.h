/* Reading a scene file for the jobs: a POV-Ray scene (a name ending in .pov, any case)
 * goes through the scene parser, anything else through the mesh importer. Private to the
 * jobs module. */
#ifndef JOBS_SCENE_LOAD_H
#define JOBS_SCENE_LOAD_H

#include "core/mesh.h"
#include "core/scene.h"
#include "core/status.h"
#include "scenes/scene_parse.h"

#include <stdbool.h>
#include <stddef.h>

/* Most -L folders one command takes. */
#define JOB_MAX_LIBRARY_PATHS 64

/* How a command finds #include files: the -L folders, in the order given (borrowed
 * strings), or, with confined (--confine, and always in the service), only the scene's own
 * folder: an absolute name, a ".." or a symlink that leads out of it is refused before the
 * file is opened, and the -L folders are not searched. */
typedef struct job__library_paths {
    const char *dirs[JOB_MAX_LIBRARY_PATHS];
    size_t n;
    bool confined;
} job__library_paths;

/* True when path ends in ".pov", compared without regard to case. */
bool job__path_is_pov(const char *path);

/* scene_parse_file(path) with lib's library paths and confinement (NULL: none, not
 * confined);
 * warnings as there (NULL discards them). An error with a position (err->file and
 * err->line set) gets "file:line:column: " put in front of its message, so that printing
 * the message alone gives the one-line form editors understand; err->file, line and
 * column keep the position. */
bo_status job__scene_load(const char *path, const job__library_paths *lib, scene **out /* out */,
                          scene_warnings *warnings, bo_error *err);

/* True when err, from job__scene_load, is a fault of the scene text: a parse error, or an
 * #include that is missing, refused or unreadable (err holds the include's position).
 * A job reports those as "parse_error", the service answers them with 422. */
bool job__scene_error_is_scene_fault(const bo_error *err);

/* The triangles of any scene file as one world-space mesh (*out, caller-owned): a .pov
 * scene through job__scene_load and scene_flatten (every instance, degenerate triangles
 * included), anything else through scene_mesh_import_file. Errors as the two say, a
 * flatten failure prefixed with the path. */
bo_status job__scene_load_mesh(const char *path, const job__library_paths *lib,
                               mesh **out /* out */, bo_error *err);

#endif
