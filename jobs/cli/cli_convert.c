/* `bvhopt convert MESH -o SCENE.pov [--normals] [--width W] [--height H] [-L DIR]...`:
 * a mesh (or the triangles of a .pov scene) as a POV-Ray scene that POV-Ray renders as
 * it is, written atomically (temp file, fsync, rename). */
#include "cli_internal.h"
#include "file_atomic.h"
#include "pov_convert.h"
#include "scene_load.h"

#include <string.h>

#define CMD        "convert"
#define MAX_PIXELS 65536u /* per side */

typedef struct convert_options {
    const char *path;
    const char *out;
    job__library_paths lib;
    pov__convert_options pov;
} convert_options;

static int size_option(const job_cli_io *io, const char *option, const char *v, uint32_t *out) {
    if (!v) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s needs a value", option);
    }
    if (!job__cli_parse_u32(v, 1, MAX_PIXELS, out)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": %s must be an integer in 1..65536, got '%s'", option, v);
    }
    return 0;
}

/* Returns -1 when the options are fine, else the exit status (help included). */
static int parse_convert_options(int argc, char **argv, const job_cli_io *io, convert_options *o) {
    pov__convert_options_defaults(&o->pov);
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        const char *v = NULL;
        int rc = job__cli_library_option(CMD, argc, argv, &i, io, &o->lib);
        if (rc >= 0) {
            if (rc != 0) {
                return rc;
            }
        } else if (job__cli_option(argc, argv, &i, "-o", &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": -o needs a file name");
            }
            o->out = v;
        } else if (job__cli_option(argc, argv, &i, "--width", &v)) {
            if ((rc = size_option(io, "--width", v, &o->pov.width)) != 0) {
                return rc;
            }
        } else if (job__cli_option(argc, argv, &i, "--height", &v)) {
            if ((rc = size_option(io, "--height", v, &o->pov.height)) != 0) {
                return rc;
            }
        } else if (strcmp(arg, "--normals") == 0) {
            o->pov.normals = true;
        } else if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            job__cli_print_usage(io, CMD);
            return JOB_CLI_EXIT_OK;
        } else if ((rc = job__cli_file_argument(CMD, io, arg, &o->path)) >= 0) {
            return rc;
        }
    }
    if (!o->path || !o->out) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": missing %s (usage: bvhopt " CMD " MESH -o SCENE.pov "
                                 "[--normals] [--width W] [--height H])",
                             o->path ? "-o SCENE.pov" : "MESH");
    }
    if (strcmp(o->path, o->out) == 0) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": -o '%s' would overwrite MESH", o->out);
    }
    return -1;
}

/* Writes the scene of m to o->out atomically. */
static bo_status write_scene(const convert_options *o, const mesh *m, pov__convert_stats *stats,
                             bo_error *err) {
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(o->out, &f, err);
    if (st != BO_OK) {
        return st;
    }
    st = pov__write_mesh_scene(job__file_atomic_stream(f), m, &o->pov, stats, err);
    if (st != BO_OK) {
        job__file_atomic_abort(f);
        return st;
    }
    return job__file_atomic_commit(f, err);
}

int job__cli_convert(int argc, char **argv, const job_cli_io *io) {
    convert_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_convert_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    o.pov.source_name = o.path;
    bo_error err;
    bo_error_clear(&err);
    mesh *m = NULL;
    pov__convert_stats stats;
    memset(&stats, 0, sizeof stats);
    bo_status st = job__scene_load_mesh(o.path, &o.lib, &m, &err);
    if (st == BO_OK && mesh_n_triangles(m) == 0) {
        /* POV-Ray refuses a mesh2 without faces. */
        st = bo_error_set(&err, BO_ERR_INVALID_ARG, "%s: no triangles to convert", o.path);
    }
    if (st == BO_OK) {
        st = write_scene(&o, m, &stats, &err);
    }
    if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else {
        job__cli_print(io,
                       "wrote %s: %u triangles, %u vertices (welded from %u)%s, camera for "
                       "%u x %u\n",
                       o.out, stats.n_triangles, stats.n_vertices, stats.n_input_vertices,
                       o.pov.normals ? ", vertex normals" : "", o.pov.width, o.pov.height);
        rc = JOB_CLI_EXIT_OK;
    }
    mesh_destroy(m);
    return rc;
}
