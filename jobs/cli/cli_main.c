/* `bvhopt main [--scene FILE] [--out DIR] [--reference povray|none] [-L DIR]...`: the main
 * job on the embedded defaults, through the whole pipeline the service runs
 * (job_pipeline.h): parse, build (sweep SAH), optimize (at most 10 s), collapse (max 8),
 * render 640 x 480, write image.exr and preview.png, render the POV-Ray reference, compare,
 * and write report.json and convergence.json into DIR. FILE may be a .pov scene or a
 * mesh (framed as `convert` does); the default is the bundled bunny. */
#include "cli_internal.h"
#include "jobs/job_pipeline.h"
#include "scene_load.h"

#include <errno.h>
#include <jansson.h>
#include <string.h>
#include <sys/stat.h>

#ifndef BO_BUNDLED_SCENE
#error "BO_BUNDLED_SCENE (the default scene of the main job) must be defined by the build"
#endif

#define CMD "main"

typedef struct main_options {
    job_spec spec;
    const char *scene_path;
    const char *out_dir;
    job__library_paths lib;
} main_options;

/* Returns -1 when the options are fine, else the exit status. */
static int parse_main_options(int argc, char **argv, const job_cli_io *io, main_options *o) {
    for (int i = 1; i < argc; ++i) {
        const char *v = NULL;
        int rc;
        if (job__cli_option(argc, argv, &i, "--scene", &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": --scene needs a value");
            }
            o->scene_path = v;
        } else if (job__cli_option(argc, argv, &i, "--out", &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": --out needs a folder");
            }
            o->out_dir = v;
        } else if (job__cli_option(argc, argv, &i, "--reference", &v)) {
            bo_error err;
            bo_error_clear(&err);
            if (job_spec_set(&o->spec, "reference", v ? v : "", &err) != BO_OK) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": --%s", err.message);
            }
        } else if ((rc = job__cli_library_option(CMD, argc, argv, &i, io, &o->lib)) >= 0) {
            if (rc != 0) {
                return rc;
            }
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            job__cli_print_usage(io, CMD); /* names the default scene (cli_help.c) */
            return JOB_CLI_EXIT_OK;
        } else {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 CMD ": unexpected argument '%s' (usage: bvhopt main [--scene "
                                     "FILE] [--out DIR] [--reference povray|none] [-L DIR]...)",
                                 argv[i]);
        }
    }
    if (o->lib.n > 0 && !job__path_is_pov(o->scene_path)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": -L applies only to a .pov scene, got '%s'", o->scene_path);
    }
    return -1;
}

static const char *str_member(json_t *o, const char *key) {
    const char *s = json_string_value(json_object_get(o, key));
    return s != NULL ? s : "";
}

/* The summary a person reads: phases, costs, render, comparison, artifacts. */
static void print_summary(const job_cli_io *io, const main_options *o,
                          const job_pipeline_result *res) {
    json_t *rep = json_loads(res->report_json, 0, NULL);
    job__cli_print(io, "bvhopt main job: %s (%u triangles) -> %s\n", o->scene_path,
                   res->triangles, o->out_dir);
    size_t i;
    json_t *ph;
    json_array_foreach(json_object_get(rep, "phases"), i, ph) {
        const char *reason = str_member(ph, "reason");
        if (strcmp(str_member(ph, "status"), "run") == 0) {
            job__cli_print(io, "  %-11s run      %8.3f s%s%s\n", str_member(ph, "name"),
                           json_number_value(json_object_get(ph, "seconds")),
                           *reason ? "  " : "", reason);
        } else {
            job__cli_print(io, "  %-11s skipped  %s\n", str_member(ph, "name"), reason);
        }
    }
    json_t *bvh = json_object_get(rep, "bvh");
    job__cli_print(io,
                   "SAH cost (C_T = %g, C_I = %g, %s): %.4f before, %.4f after (%.2f%% lower)\n",
                   json_number_value(json_object_get(bvh, "ct")),
                   json_number_value(json_object_get(bvh, "ci")), str_member(bvh, "leaf_policy"),
                   res->sah_cost_before, res->sah_cost_after,
                   json_number_value(json_object_get(bvh, "reduction_pct")));
    json_t *r = json_object_get(rep, "render");
    job__cli_print(io, "render: %lld x %lld, %lld rays, %.2f Mrays/s, %.4f s\n",
                   (long long)json_integer_value(json_object_get(r, "width")),
                   (long long)json_integer_value(json_object_get(r, "height")),
                   (long long)json_integer_value(json_object_get(r, "total_rays")),
                   json_number_value(json_object_get(r, "mrays_per_second")),
                   res->render_seconds);
    job__cli_print(io, "verdict against POV-Ray: %s", str_member(rep, "verdict"));
    if (res->compared) {
        job__cli_print(io, " (mean error %.3g)", res->mean_error);
    }
    job__cli_print(io, "\nartifacts:");
    for (size_t a = 0; a < res->n_artifacts; ++a) {
        job__cli_print(io, " %s", res->artifacts[a].name);
    }
    job__cli_print(io, "\ntotal: %.3f s\n", res->total_seconds);
    json_decref(rep);
}

int job__cli_main(int argc, char **argv, const job_cli_io *io) {
    main_options o;
    memset(&o, 0, sizeof o);
    job_spec_defaults(&o.spec);
    (void)snprintf(o.spec.scene, sizeof o.spec.scene, "main");
    o.spec.reference_povray = true;
    o.scene_path = BO_BUNDLED_SCENE;
    o.out_dir = "bvhopt-main";
    int rc = parse_main_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    if (mkdir(o.out_dir, 0755) != 0 && errno != EEXIST) {
        return job__cli_fail(io, JOB_CLI_EXIT_INPUT, CMD ": cannot create %s: %s", o.out_dir,
                             strerror(errno));
    }
    job_pipeline_input in;
    memset(&in, 0, sizeof in);
    in.spec = &o.spec;
    in.scene_path = o.scene_path;
    in.include_dirs = o.lib.dirs;
    in.n_include_dirs = o.lib.n;
    in.confined = o.lib.confined;
    in.out_dir = o.out_dir;
    job_pipeline_result res;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_pipeline_run(&in, NULL, &res, &err);
    if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else {
        print_summary(io, &o, &res);
        rc = res.compared && !res.pass
                 ? job__cli_fail(io, JOB_CLI_EXIT_INPUT, CMD ": the image FAILS against POV-Ray")
                 : JOB_CLI_EXIT_OK;
    }
    job_pipeline_result_release(&res);
    return rc;
}
