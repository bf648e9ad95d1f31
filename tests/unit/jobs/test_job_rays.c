/* What the job's own rays say in a job (jobs/pipeline/ray_judge.h): the report prices both
 * trees on the sample and traces the cheaper one (the render time is given for the tree
 * traced), the convergence series carries the checkpoints' ray costs, the rays
 * objective never keeps a tree the sample prices above the start, every objective gives
 * the same image, and a bad objective is refused by name. Scenes: generated ones (random
 * shapes, a hairball, a room) from several seeds, with and without shadow lights. */
#include "check.h"
#include "jobs/job_pipeline.h"
#include "pov_generate.h"
#include "temp_tree.h"

#include <dirent.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define SCENES BO_SOURCE_DIR "/scenes/files/"

static char tmp_root[256];
static int n_dirs;

static void fresh_dir(char *buf, size_t size) {
    snprintf(buf, size, "%s/run%d", tmp_root, n_dirs++);
    CHECK_EQ(mkdir(buf, 0755), 0);
}

static json_t *get(json_t *o, const char *path) {
    char buf[200];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *k = strtok(buf, "."); k != NULL && o != NULL; k = strtok(NULL, ".")) {
        o = json_object_get(o, k);
    }
    return o;
}

static double num(json_t *o, const char *path) {
    json_t *v = get(o, path);
    CHECK(json_is_number(v));
    return json_number_value(v);
}

typedef struct job_out {
    json_t *report, *convergence;
    char image_sha[65];
} job_out;

static void run_job(const char *scene, job_objective obj, bool optimize, job_out *out) {
    char dir[300];
    fresh_dir(dir, sizeof dir);
    job_spec s;
    job_spec_defaults(&s);
    snprintf(s.scene, sizeof s.scene, "gen");
    s.width = 96;
    s.height = 72;
    s.time_limit = 0.5;
    s.objective = obj;
    s.optimize = optimize;
    job_pipeline_input in;
    memset(&in, 0, sizeof in);
    in.spec = &s;
    in.scene_path = scene;
    in.out_dir = dir;
    job_pipeline_result res;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_pipeline_run(&in, NULL, &res, &err), &err);
    out->report = json_loads(res.report_json, 0, NULL);
    CHECK(out->report != NULL);
    char conv[400];
    snprintf(conv, sizeof conv, "%s/convergence.json", dir);
    out->convergence = json_load_file(conv, 0, NULL);
    CHECK(out->convergence != NULL);
    out->image_sha[0] = '\0';
    for (size_t i = 0; i < res.n_artifacts; ++i) {
        if (strcmp(res.artifacts[i].name, "image.exr") == 0) {
            memcpy(out->image_sha, res.artifacts[i].sha256, 65);
        }
    }
    CHECK(out->image_sha[0] != '\0');
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);
}

static void free_out(job_out *o) {
    json_decref(o->report);
    json_decref(o->convergence);
}

/* The report's "rays" against itself and the convergence series. */
static void check_rays_section(const job_out *o, bool optimized, bool shadows, job_objective obj) {
    json_t *rays = get(o->report, "rays");
    CHECK(json_is_object(rays));
    /* 96 x 72, every 8th pixel: 12 x 9 camera rays. */
    CHECK_EQ((long long)num(rays, "sample.primary_rays"), 108);
    CHECK_EQ(num(rays, "sample.shadow_rays") > 0, shadows);
    CHECK_STR_EQ(json_string_value(get(rays, "sample.objective")), job_objective_name(obj));
    const char *used = json_string_value(get(rays, "tree_used"));
    CHECK(used != NULL);
    double t = num(o->report, "render.render_seconds");
    if (!optimized) {
        CHECK_STR_EQ(used, "initial");
        CHECK(json_is_null(get(rays, "trees.optimized")));
        CHECK_DBL_EQ(num(rays, "trees.initial.render_seconds"), t);
        return;
    }
    double ci = num(rays, "trees.initial.ray_cost.total");
    double co = num(rays, "trees.optimized.ray_cost.total");
    CHECK_DBL_GT(ci, 0.0);
    CHECK_DBL_GT(co, 0.0);
    /* Never slower by the sample: the cheaper tree is traced, ties to the optimized. */
    bool initial_used = ci < co;
    CHECK_STR_EQ(used, initial_used ? "initial" : "optimized");
    const char *other =
        initial_used ? "trees.optimized.render_seconds" : "trees.initial.render_seconds";
    CHECK(json_is_null(get(rays, other)));
    CHECK_DBL_EQ(
        num(rays, initial_used ? "trees.initial.render_seconds" : "trees.optimized.render_seconds"),
        t);
    CHECK_EQ(json_is_null(get(rays, "trees.initial.ray_cost.shadow")), !shadows);
    /* The per-pixel total is the camera ray's cost plus the pixel's shadow rays'. */
    double np = num(rays, "trees.optimized.ray_cost.primary_rays");
    double ns = num(rays, "trees.optimized.ray_cost.shadow_rays");
    double sh = shadows ? num(rays, "trees.optimized.ray_cost.shadow") : 0.0;
    CHECK_NEAR(co, num(rays, "trees.optimized.ray_cost.primary") + sh * ns / np, 1e-9 * co);
    /* The rays objective keeps no tree priced above the start (batch 0 is a checkpoint). */
    if (obj == JOB_OBJECTIVE_RAYS) {
        CHECK_DBL_LE(co, ci);
        CHECK_STR_EQ(used, "optimized");
    }
    /* Every checkpoint's ray cost is in the series: batches 0, 1, 2, 3, 4, 6, the
     * powers of two and the last batch. */
    json_t *pts = get(o->convergence, "points");
    CHECK(json_is_array(pts));
    size_t n_ck = 0, i;
    json_t *p;
    json_array_foreach(pts, i, p) {
        json_t *rp = json_array_get(p, 5);
        if (!json_is_null(rp)) {
            ++n_ck;
            long long b = (long long)json_number_value(json_array_get(p, 1));
            CHECK(b <= 4 || b == 6 || (b & (b - 1)) == 0 || i + 1 == json_array_size(pts));
            CHECK_EQ(json_is_null(json_array_get(p, 6)), !shadows);
        }
    }
    CHECK_GE(n_ck, 2);
    /* The tree kept is the last point's, or (rays objective) the best checkpoint's; the
     * start is the first point's. */
    json_t *kept = json_array_get(pts, json_array_size(pts) - 1), *first = json_array_get(pts, 0);
    if (json_is_true(get(rays, "kept_checkpoint"))) {
        long long best = (long long)num(rays, "sample.best_checkpoint_batch");
        json_array_foreach(pts, i, p) {
            if ((long long)json_number_value(json_array_get(p, 1)) == best) {
                kept = p;
            }
        }
    }
    CHECK_DBL_EQ(json_number_value(json_array_get(kept, 5)),
                 num(rays, "trees.optimized.ray_cost.primary"));
    CHECK_DBL_EQ(json_number_value(json_array_get(first, 5)),
                 num(rays, "trees.initial.ray_cost.primary"));
    CHECK_EQ((long long)n_ck, (long long)num(rays, "sample.checkpoints"));
    CHECK_STR_EQ(json_string_value(json_array_get(get(o->convergence, "columns"), 5)),
                 "ray_cost_primary");
}

static void gen_scene(const char *path, pov__gen_kind kind, uint64_t seed) {
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    uint32_t lo, hi, def;
    pov__gen_size_range(kind, &lo, &hi, &def);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(pov__generate(f, kind, seed, def, &err), &err);
    CHECK_EQ(fclose(f), 0);
}

/* Generated scenes, every objective: consistent reports, one image. */
static void test_objectives_on_generated_scenes(void) {
    static const pov__gen_kind kinds[] = {POV_GEN_RANDOM, POV_GEN_HAIRBALL, POV_GEN_ROOM};
    for (size_t k = 0; k < sizeof kinds / sizeof kinds[0]; ++k) {
        for (uint64_t seed = 1; seed <= 2; ++seed) {
            char scene[400];
            snprintf(scene, sizeof scene, "%s/gen_%s_%llu.pov", tmp_root,
                     pov__gen_kind_name(kinds[k]), (unsigned long long)seed);
            gen_scene(scene, kinds[k], seed);
            char first_sha[65] = "";
            for (int obj = 0; obj < 3; ++obj) {
                job_out o;
                run_job(scene, (job_objective)obj, true, &o);
                bool shadows = num(o.report, "scene.shadow_lights") > 0;
                check_rays_section(&o, true, shadows, (job_objective)obj);
                if (first_sha[0] == '\0') {
                    memcpy(first_sha, o.image_sha, 65);
                }
                CHECK_STR_EQ(o.image_sha, first_sha); /* the same image for every tree */
                /* The start's price comes from the first checkpoint: the built tree in
                 * the leaf policy, as a job without optimizing prices it itself. */
                if (obj == 0) {
                    job_out plain;
                    run_job(scene, (job_objective)obj, false, &plain);
                    CHECK_DBL_EQ(num(o.report, "rays.trees.initial.ray_cost.total"),
                                 num(plain.report, "rays.trees.initial.ray_cost.total"));
                    CHECK_STR_EQ(plain.image_sha, first_sha);
                    free_out(&plain);
                }
                free_out(&o);
            }
        }
    }
}

/* A few triangles lit by shadowless lights only. */
static void shadowless_scene(const char *path) {
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    fprintf(f, "#version 3.7;\n"
               "camera { location <0, 3, -6> look_at <0, 0.5, 0> }\n"
               "light_source { <-3, 6, -2> color rgb 1 shadowless }\n"
               "light_source { <3, 4, -3> color rgb 0.5 shadowless }\n"
               "mesh { triangle { <-4,0,-4>, <4,0,-4>, <4,0,4> }\n"
               "  triangle { <-4,0,-4>, <4,0,4>, <-4,0,4> }\n"
               "  triangle { <-1.5,0.2,0>, <-0.5,1.5,0>, <0.5,0.2,0> }\n"
               "  triangle { <1,0.1,1>, <2,1.5,1>, <3,0.1,1> }\n"
               "  triangle { <-2,0.1,2>, <-1,2,2>, <0,0.1,2> }\n"
               "  pigment { color rgb 0.8 } }\n");
    CHECK_EQ(fclose(f), 0);
}

/* Without optimizing the built tree is priced and traced; without shadow lights the
 * sample has no shadow rays. */
static void test_not_optimized_and_no_shadows(void) {
    char scene[400];
    snprintf(scene, sizeof scene, "%s/shadowless.pov", tmp_root);
    shadowless_scene(scene);
    job_out o;
    run_job(scene, JOB_OBJECTIVE_RAYS, false, &o);
    CHECK_EQ((long long)num(o.report, "scene.shadow_lights"), 0);
    check_rays_section(&o, false, false, JOB_OBJECTIVE_RAYS);
    free_out(&o);
    run_job(scene, JOB_OBJECTIVE_SAH, true, &o);
    check_rays_section(&o, true, false, JOB_OBJECTIVE_SAH);
    free_out(&o);
    run_job(SCENES "render_no_shadow_lights.pov", JOB_OBJECTIVE_SAH_EP, true, &o);
    check_rays_section(&o, true, true, JOB_OBJECTIVE_SAH_EP);
    free_out(&o);
}

/* A camera that sees nothing: no hit, no end point. Every objective still runs (sah-ep
 * falls back to the SAH's measure) and the image is the background. */
static void test_camera_sees_nothing(void) {
    char scene[400];
    snprintf(scene, sizeof scene, "%s/away.pov", tmp_root);
    FILE *f = fopen(scene, "w");
    CHECK(f != NULL);
    fprintf(f, "#version 3.7;\n"
               "camera { location <0, 0, -5> look_at <0, 0, -10> }\n"
               "light_source { <0, 5, -5> color rgb 1 }\n"
               "mesh { triangle { <-1,0,0>, <1,0,0>, <0,1,0> }\n"
               "  triangle { <-1,0,1>, <1,0,1>, <0,1,1> }\n"
               "  triangle { <-1,0,2>, <1,0,2>, <0,1,2> }\n"
               "  triangle { <-1,0,3>, <1,0,3>, <0,1,3> }\n"
               "  triangle { <-1,0,4>, <1,0,4>, <0,1,4> }\n"
               "  pigment { color rgb 1 } }\n");
    CHECK_EQ(fclose(f), 0);
    for (int obj = 0; obj < 3; ++obj) {
        job_out o;
        run_job(scene, (job_objective)obj, true, &o);
        CHECK_EQ((long long)num(o.report, "rays.sample.hits"), 0);
        CHECK_EQ((long long)num(o.report, "rays.sample.shadow_rays"), 0);
        check_rays_section(&o, true, false, (job_objective)obj);
        free_out(&o);
    }
}

/* The objective in a spec: by name, canonical, a bad one refused with the choices. */
static void test_spec_objective(void) {
    job_spec s;
    job_spec_defaults(&s);
    CHECK_EQ(s.objective, JOB_OBJECTIVE_RAYS);
    bo_error err;
    bo_error_clear(&err);
    const char *ok = "{\"scene\": \"x\", \"bvh\": {\"objective\": \"sah-ep\"}}";
    CHECK_OK(job_spec_from_json(ok, strlen(ok), &s, &err), &err);
    CHECK_EQ(s.objective, JOB_OBJECTIVE_SAH_EP);
    char *text = job_spec_to_json(&s);
    CHECK_CONTAINS(text, "\"objective\":\"sah-ep\"");
    free(text);
    const char *bad = "{\"scene\": \"x\", \"bvh\": {\"objective\": \"fast\"}}";
    CHECK_EQ(job_spec_from_json(bad, strlen(bad), &s, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "objective");
    CHECK_CONTAINS(err.message, "one of sah, sah-ep, rays");
    CHECK_OK(job_spec_set(&s, "objective", "sah", &err), &err);
    CHECK_EQ(s.objective, JOB_OBJECTIVE_SAH);
}

int main(int argc, char **argv) {
    snprintf(tmp_root, sizeof tmp_root, "/tmp/bo_test_job_rays_%d", (int)getpid());
    CHECK_EQ(mkdir(tmp_root, 0755), 0);
    static const bo_test_case cases[] = {
        BO_TEST(test_spec_objective), BO_TEST(test_not_optimized_and_no_shadows),
        BO_TEST(test_camera_sees_nothing), BO_TEST(test_objectives_on_generated_scenes)};
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    DIR *d = opendir(tmp_root);
    if (d != NULL) {
        struct dirent *e;
        char path[700];
        while ((e = readdir(d)) != NULL) {
            if (e->d_name[0] != '.' &&
                snprintf(path, sizeof path, "%s/%s", tmp_root, e->d_name) < (int)sizeof path) {
                remove(path);
            }
        }
        closedir(d);
    }
    rmdir(tmp_root);
    return rc;
}
