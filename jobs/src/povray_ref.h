/* Rendering a reference image with POV-Ray 3.7 exactly as povray-reference.md section 1
 * says: an empty POVINI file, an explicit argv through posix_spawn (never a shell), the
 * scene's folder as working directory, a timeout, stderr captured. Private to jobs. */
#ifndef JOBS_POVRAY_REF_H
#define JOBS_POVRAY_REF_H

#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define JOB_POVRAY_INCLUDE_DIR "/usr/share/povray-3.7/include"

typedef struct job__povray_options {
    const char *program;     /* looked up on PATH; default "povray" */
    const char *include_dir; /* +L; default JOB_POVRAY_INCLUDE_DIR when it exists, else none */
    double timeout_seconds;  /* the child is killed after this; default 300 */
} job__povray_options;

void job__povray_options_defaults(job__povray_options *opt);

/* Renders `scene_path` at width x height into the EXR file `out_exr` (half RGB, ZIP,
 * linear) with
 *   POVINI=<empty ini> povray +I<scene> +O<out> +FE +W<w> +H<h> -A +Q9 -UA -D +WT1
 *          +L<include dir> -GR -GS
 * run in the scene's folder. opt NULL means defaults. Fails with BO_ERR_EXTERNAL when
 * POV-Ray cannot be started, times out (it is killed), exits non-zero (the message then
 * holds its first "File '...' line N: Parse Error: ..." or, without one, its last stderr
 * line), or writes no image; BO_ERR_IO for the temp folder; BO_ERR_NOMEM. */
bo_status job__povray_render(const char *scene_path, const char *out_exr, uint32_t width,
                             uint32_t height, const job__povray_options *opt, bo_error *err);

/* The first POV-Ray parse error in `text` (its stderr): "File 'f' line n: Parse Error:
 * msg", with a message wrapped onto the next line joined by a space, into buf. Returns
 * false, with buf empty, when there is none. */
bool job__povray_parse_error(const char *text, char *buf, size_t size);

/* Runs `program --version` (NULL: "povray") and copies its banner line ("POV-Ray
 * 3.7.0.10.unofficial") into buf. BO_ERR_EXTERNAL when it cannot run or prints none. */
bo_status job__povray_version(const char *program, char *buf, size_t size, bo_error *err);

#endif
