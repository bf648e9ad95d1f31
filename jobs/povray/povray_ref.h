/* Rendering a reference image with POV-Ray 3.7 exactly as povray-reference.md section 1
 * says: an empty POVINI file, an explicit argv through fork and execve (never a shell),
 * the scene's folder as working directory, a timeout, stderr captured. POV-Ray never
 * outlives its run: it runs in its own process group, which is killed whole on a cancel
 * or a timeout, and it gets SIGKILL if the thread that started it dies (a crash of the
 * daemon); a pid file lets start-up after a crash find one that survived even so.
 * Linux only (prctl). Private to jobs. */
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
    double timeout_seconds;  /* the child is killed after this; default 300; <= 0 = none */
    /* Where the empty POVINI file and the captured stderr go, as povray.tmp.ini and
     * povray.tmp.stderr (removed after the run; a crash leaves them to the *.tmp.*
     * sweep). Default NULL: a fresh /tmp/bvhopt-povray-XXXXXX folder. */
    const char *scratch_dir;
    /* Default NULL. Else, while POV-Ray runs, this file holds "PID PGID START\n" (START:
     * field 22 of /proc/PID/stat, which tells a reused pid apart; the group id is the
     * pid), written whole (temp, fsync, rename) once POV-Ray is exec'd and removed just
     * before it is reaped, so that a process that outlived a crash can be found and
     * killed at the next start-up (svc_orphans). */
    const char *pid_file;
    /* Polled about every 5 ms while POV-Ray runs; true kills its process group and the
     * render fails with BO_ERR_CANCELLED. Called on the calling thread. Default NULL. */
    bool (*cancel)(void *user);
    void *user;
} job__povray_options;

void job__povray_options_defaults(job__povray_options *opt);

/* Renders `scene_path` at width x height into the EXR file `out_exr` (half RGB, ZIP,
 * linear) with
 *   POVINI=<empty ini> povray +I<scene> +O<out> +FE +W<w> +H<h> -A +Q9 -UA -D +WT1
 *          +L<include dir> -GR -GS
 * run in the scene's folder, in a process group of its own. opt NULL means defaults.
 * Fails with BO_ERR_CANCELLED when opt->cancel said so; BO_ERR_EXTERNAL when POV-Ray
 * cannot be started, times out ("timed out", the message says), exits non-zero (the
 * message then holds its first "File '...' line N: Parse Error: ..." or, without one,
 * its last stderr line), or writes no image; BO_ERR_IO for the scratch files or the pid
 * file; BO_ERR_INTERNAL when waiting for it fails; BO_ERR_NOMEM. On every return the
 * child and every process of its group have been sent SIGKILL or have exited, and the
 * child has been reaped.
 *
 * The child gets PR_SET_PDEATHSIG(SIGKILL), which Linux sends when the *thread* that
 * forked it exits. The calling thread waits here until the child is reaped, so it exits
 * first only when the whole process dies (kill -9, a crash): any caller qualifies. That
 * signal reaches the child alone, not processes it started; POV-Ray 3.7 run this way
 * (-D, an empty POVINI, so no shell-out commands) starts none. Only async-signal-safe
 * calls run between fork and exec, so this is safe from a multithreaded process. */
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
