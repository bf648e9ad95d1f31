/* Reading POV-Ray 3.7 triangle scenes (.pov) into the core scene model.
 *
 * The language read is the subset that mesh scenes use: #version, #include, #declare and
 * #local; float, vector and colour expressions; camera, light_source, background,
 * global_settings { assumed_gamma ambient_light }; mesh, mesh2, triangle, smooth_triangle,
 * union and object; texture, pigment and finish; translate, rotate, scale, matrix;
 * no_shadow; the colour names of colors.inc. Semantics follow POV-Ray 3.7 as pinned in
 * povray-reference.md (sections 3, 4, 6, 8). Anything else POV-Ray knows (sphere,
 * #macro, #while, isosurface, ...) is an error naming the construct: never skipped.
 *
 * Errors: the first one stops the parse. err->file/line/column hold its position (the
 * file is the one the token is in: an included file, say) and err->message reads like
 * "expected '}' to close mesh2 opened at 10:3, found 'vertex_vectors'", without the
 * position prefix, which callers print as "file:line:column: message".
 *
 * #include "name": looked up in the folder of the including file, then in each library
 * path in order (POV-Ray itself looks in its working directory; run it from the scene's
 * folder to get the same result). "colors.inc" is built in: its common colour names are
 * defined without reading any file. */
#ifndef SCENES_SCENE_PARSE_H
#define SCENES_SCENE_PARSE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/scene.h"
#include "core/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct scene_parse_options {
    /* Folders searched for #include after the including file's own folder. Borrowed. */
    const char *const *library_paths;
    size_t n_library_paths;
    /* Service mode: includes must stay inside the main scene's folder: no absolute
     * names, no "..", no symlink (of the file or of a folder on the way) that leads out of
     * it, and the library paths are not searched. */
    bool confined;
    /* For scene_parse_string: the folder includes are resolved in. NULL: any #include
     * other than "colors.inc" is an error. Ignored by scene_parse_file. */
    const char *base_dir;
    uint32_t max_include_depth; /* default 16 nested files */
    /* default 64: blocks and expression nesting together, counted within each object
     * (union and object blocks are not counted here but in max_object_nesting) */
    uint32_t max_nesting;
    /* default 100000: union and object blocks nested in one another. They are read with
     * a heap stack, not recursion; the cap bounds its memory (about 200 bytes a level). */
    uint32_t max_object_nesting;
    uint64_t max_file_bytes;    /* per file, default 2 GiB */
    uint32_t max_warnings;      /* warnings stored (all are counted), default 1000 */
} scene_parse_options;

void scene_parse_options_defaults(scene_parse_options *opt);

/* One parse warning: POV-Ray's ("Degenerate triangle. Please remove.") and ours. */
typedef struct scene_warning {
    const char *file;
    uint32_t line, column;
    const char *message;
} scene_warning;

typedef struct scene_warnings scene_warnings;

bo_status scene_warnings_create(scene_warnings **out /* out */, bo_error *err);
void scene_warnings_destroy(scene_warnings *w); /* NULL-safe */
/* Warnings stored, in the order they were found (at most max_warnings per parse). */
size_t scene_warnings_count(const scene_warnings *w);
/* Borrowed; valid until the warnings are destroyed. i < scene_warnings_count. */
const scene_warning *scene_warnings_get(const scene_warnings *w, size_t i);
/* All warnings found, including those past the storage cap. */
uint64_t scene_warnings_total(const scene_warnings *w);

/* Parses the scene file at `path` into a new scene (*out, owned by the caller, released
 * with scene_destroy). opt NULL means defaults; warnings NULL discards them (they are
 * appended otherwise). On failure *out is NULL. Fails with
 * - BO_ERR_PARSE: the language (position in err, see above), including include cycles
 *   ("include cycle: a.pov -> b.inc -> a.pov") and semantic errors POV-Ray reports at
 *   parse time (face index out of range, "No triangles in triangle mesh", ...);
 * - BO_ERR_NOT_FOUND: an include file found nowhere (position of the #include), or
 *   a refused one in confined mode (BO_ERR_INVALID_ARG then, with the reason);
 * - BO_ERR_IO: a file cannot be read; BO_ERR_LIMIT: a file over max_file_bytes, nesting or
 *   include depth past its cap, or more than 2^32-1 of something;
 * - BO_ERR_NOMEM. */
bo_status scene_parse_file(const char *path, const scene_parse_options *opt,
                           scene **out /* out */, scene_warnings *warnings, bo_error *err);

/* Same, from memory: `text` (len bytes, need not be NUL-terminated) is named `name` in
 * messages. For tests and fuzzing. */
bo_status scene_parse_string(const char *text, size_t len, const char *name,
                             const scene_parse_options *opt, scene **out /* out */,
                             scene_warnings *warnings, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
