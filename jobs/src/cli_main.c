/* `bvhopt main [--scene FILE] [-L DIR]...`: the main job on the embedded defaults. It runs
 * a fixed list of steps over one job state, then prints a short report. The steps are a
 * table so that more (render) slot in before the report later. FILE may be a mesh or a
 * .pov scene (build_run.h); -L gives the scene's #include folders. */
#include "build_run.h"
#include "cli_internal.h"
#include "optimize_run.h"

#include <string.h>

#ifndef BO_BUNDLED_SCENE
#error "BO_BUNDLED_SCENE (the default scene of the main job) must be defined by the build"
#endif

/* The optimizer's time limit in the main job, in seconds. */
#define MAIN_OPTIMIZE_SECONDS 10.0

/* The main job's state, shared by its steps. */
typedef struct main_job {
    job__build_spec spec;
    job__build_result res;
    job__optimize_run opt;
} main_job;

typedef struct main_step {
    const char *name;
    bo_status (*run)(main_job *job, bo_error *err);
} main_step;

static bo_status step_import(main_job *job, bo_error *err) {
    return job__build_import(&job->spec, &job->res, err);
}

static bo_status step_build(main_job *job, bo_error *err) {
    return job__build_tree(&job->spec, &job->res, err);
}

/* Optimizes the one-triangle-per-leaf tree, tracking the cost after the collapse that
 * follows (the spec collapses), so the tree kept is the best collapsed one. */
static bo_status step_optimize(main_job *job, bo_error *err) {
    return job__optimize_tree(&job->spec, &job->res, &job->opt, err);
}

static bo_status step_collapse(main_job *job, bo_error *err) {
    bo_status st = job__build_collapse(&job->spec, &job->res, err);
    if (st == BO_OK) {
        job__optimize_measure(&job->spec, &job->res, &job->opt);
    }
    return st;
}

/* In order. Later: {"render", step_render}. */
static const main_step main_steps[] = {
    {"import", step_import},
    {"build", step_build},
    {"optimize", step_optimize},
    {"collapse", step_collapse},
};

/* The embedded defaults: sweep SAH, default costs, the optimizer's defaults with a
 * 10 s time limit, SAH collapse with leaves up to 8. */
static void main_job_defaults(main_job *job) {
    job__build_spec_defaults(&job->spec);
    job->spec.path = BO_BUNDLED_SCENE;
    job->spec.build.builder = BVH_BUILDER_SWEEP;
    bvh_collapse_config collapse;
    bvh_collapse_config_defaults(&collapse);
    job->spec.collapse = true;
    job->spec.max_leaf_size = collapse.max_leaf_size;
    job->spec.cost = collapse.cost;
    job__build_result_init(&job->res);
    job__optimize_run_init(&job->opt);
    job->opt.cfg.time_limit = MAIN_OPTIMIZE_SECONDS;
}

/* Returns -1 when the options are fine, else the exit status. */
static int parse_main_options(int argc, char **argv, const job_cli_io *io, main_job *job) {
    int rc = -1;
    for (int i = 1; i < argc; ++i) {
        const char *v = NULL;
        if (job__cli_option(argc, argv, &i, "--scene", &v)) {
            if (!v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "main: --scene needs a value");
            }
            job->spec.path = v;
        } else if ((rc = job__cli_library_option("main", argc, argv, &i, io, &job->spec.lib)) >=
                   0) {
            if (rc != 0) {
                return rc;
            }
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            job__cli_print_usage(io, "main");
            job__cli_print(io, "  default scene: %s\n", BO_BUNDLED_SCENE);
            return JOB_CLI_EXIT_OK;
        } else {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 "main: unexpected argument '%s' (usage: bvhopt main "
                                 "[--scene FILE] [-L DIR]...)",
                                 argv[i]);
        }
    }
    if (job->spec.lib.n > 0 && !job__path_is_pov(job->spec.path)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             "main: -L applies only to a .pov scene, got '%s'", job->spec.path);
    }
    return -1;
}

int job__cli_main(int argc, char **argv, const job_cli_io *io) {
    main_job job;
    main_job_defaults(&job);
    int rc = parse_main_options(argc, argv, io, &job);
    if (rc >= 0) {
        return rc;
    }
    bo_error err;
    bo_error_clear(&err);
    bo_status st = BO_OK;
    for (size_t s = 0; s < sizeof main_steps / sizeof main_steps[0] && st == BO_OK; ++s) {
        st = main_steps[s].run(&job, &err);
        /* A scene error with a position already reads "file:line:column: message", the
         * form editors jump to; it stays at the start of the line. */
        if (st != BO_OK && !(err.file[0] != '\0' && err.line > 0)) {
            bo_error_prefix(&err, "main job, %s step: ", main_steps[s].name);
        }
    }
    if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else {
        job__cli_print(io, "bvhopt main job\n");
        job__cli_print_report(io, &job.spec, &job.res);
        job__cli_print_optimize_summary(io, &job.spec, &job.opt);
        rc = JOB_CLI_EXIT_OK;
    }
    job__optimize_run_release(&job.opt);
    job__build_result_release(&job.res);
    return rc;
}
