/* The job pipeline (jobs/job_pipeline.h) end to end on small scenes: every phase run or
 * skipped with its reason, artifacts listed with the sizes and SHA-256 of the files
 * actually published (and no temp file left), the failure reasons (parse_error, limit,
 * canceled, timeout), the hooks' order, a mesh file framed as a scene, and two pipelines
 * on two threads giving the same image. Without povray the other cases run, then the
 * test exits 77, skipped (fails under CI=true: need_povray.h). */
#include "check.h"
#include "jobs/job_pipeline.h"
#include "jobs/sha256.h"
#include "need_povray.h"
#include "pov_generate.h"
#include "temp_tree.h"

#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define SCENES BO_SOURCE_DIR "/scenes/files/"

static char tmp_root[256];

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
static int n_dirs;

static void fresh_dir(char *buf, size_t size) {
    snprintf(buf, size, "%s/run%d", tmp_root, n_dirs++);
    CHECK_EQ(mkdir(buf, 0755), 0);
}

/* Set when the POV-Ray case found no povray: the test then ends skipped (or failed under
 * CI) once the other cases passed, never passed. */
static bool povray_missing;

static void small_spec(job_spec *s, const char *name) {
    job_spec_defaults(s);
    snprintf(s->scene, sizeof s->scene, "%s", name);
    s->width = 64;
    s->height = 48;
    s->time_limit = 0.5;
}

static bo_status run(const job_spec *spec, const char *scene, const char *dir,
                     const job_pipeline_hooks *hooks, job_pipeline_limits lim,
                     job_pipeline_result *res, bo_error *err) {
    job_pipeline_input in;
    memset(&in, 0, sizeof in);
    in.spec = spec;
    in.scene_path = scene;
    in.out_dir = dir;
    in.limits = lim;
    bo_error_clear(err);
    return job_pipeline_run(&in, hooks, res, err);
}

static json_t *phase(json_t *report, const char *name) {
    size_t i;
    json_t *p;
    json_array_foreach(json_object_get(report, "phases"), i, p) {
        if (strcmp(json_string_value(json_object_get(p, "name")), name) == 0) {
            return p;
        }
    }
    return NULL;
}

static const char *phase_status(json_t *report, const char *name) {
    return json_string_value(json_object_get(phase(report, name), "status"));
}

static const char *phase_reason(json_t *report, const char *name) {
    const char *r = json_string_value(json_object_get(phase(report, name), "reason"));
    return r != NULL ? r : "";
}

/* Every listed artifact is the file on disk, and no temp file is left. */
static void check_artifacts(const job_pipeline_result *res, const char *dir) {
    for (size_t i = 0; i < res->n_artifacts; ++i) {
        const job_pipeline_artifact *a = &res->artifacts[i];
        FILE *f = fopen(a->path, "rb");
        CHECK(f != NULL);
        if (f == NULL) {
            continue;
        }
        job_sha256 h;
        job_sha256_init(&h);
        unsigned char buf[8192];
        size_t n;
        int64_t total = 0;
        while ((n = fread(buf, 1, sizeof buf, f)) > 0) {
            job_sha256_update(&h, buf, n);
            total += (int64_t)n;
        }
        fclose(f);
        char hex[65];
        job_sha256_final_hex(&h, hex);
        CHECK_STR_EQ(hex, a->sha256);
        CHECK_EQ(total, a->bytes);
    }
    DIR *d = opendir(dir);
    struct dirent *e;
    while (d != NULL && (e = readdir(d)) != NULL) {
        CHECK(strstr(e->d_name, ".tmp") == NULL);
    }
    if (d != NULL) {
        closedir(d);
    }
}

static bool listed(const job_pipeline_result *res, const char *name) {
    for (size_t i = 0; i < res->n_artifacts; ++i) {
        if (strcmp(res->artifacts[i].name, name) == 0) {
            return true;
        }
    }
    return false;
}

static void test_full_with_reference(void) {
    if (!bo_test_find_povray(NULL, 0)) {
        povray_missing = true;
        return;
    }
    char dir[300];
    fresh_dir(dir, sizeof dir);
    job_spec s;
    small_spec(&s, "a_flat_mesh2_shadows");
    s.reference_povray = true;
    job_pipeline_result res;
    bo_error err;
    job_pipeline_limits lim = {0, 0};
    CHECK_OK(run(&s, SCENES "a_flat_mesh2_shadows.pov", dir, NULL, lim, &res, &err), &err);
    CHECK(res.fail_reason == NULL);
    CHECK(res.compared && res.pass);
    CHECK_EQ(res.n_artifacts, 8);
    static const char *const names[] = {"image.exr",   "preview.png",     "reference.exr",
                                        "diff.exr",    "reference.png",   "diff.png",
                                        "report.json", "convergence.json"};
    for (size_t i = 0; i < 8; ++i) {
        CHECK(listed(&res, names[i]));
    }
    check_artifacts(&res, dir);
    json_t *rep = json_loads(res.report_json, 0, NULL);
    CHECK(rep != NULL);
    static const char *const phases[] = {"parsing",    "building",  "optimizing",
                                         "collapsing", "rendering", "encoding",
                                         "reference",  "comparing", "reporting"};
    for (size_t i = 0; i < 9; ++i) {
        CHECK_STR_EQ(phase_status(rep, phases[i]), "run");
    }
    CHECK_STR_EQ(json_string_value(json_object_get(rep, "verdict")), "PASS");
    json_t *cmp = json_object_get(rep, "comparison");
    CHECK_STR_EQ(json_string_value(json_object_get(cmp, "raw_verdict")), "PASS");
    CHECK(json_is_object(json_object_get(cmp, "explained")));
    CHECK_STR_EQ(json_string_value(json_object_get(json_object_get(rep, "render"), "intersect")),
                 "watertight");
    CHECK_CONTAINS(json_string_value(json_object_get(json_object_get(rep, "versions"), "povray")),
                   "POV-Ray");
    CHECK(json_is_string(json_object_get(json_object_get(rep, "scene"), "sha256")));
    json_decref(rep);
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);
}

/* A scene far from the origin, where POV-Ray's float numerics speckle the image: the
 * job's raw comparison fails, the explaining verdict re-traces the differing pixels
 * with POV-Ray's test and passes, and the artefact class image is an artifact. With
 * render.intersect povray the job renders with POV-Ray's test and passes as it is. */
static void test_far_scene_explained(void) {
    if (!bo_test_find_povray(NULL, 0)) {
        povray_missing = true;
        return;
    }
    char dir[300], scene[400];
    fresh_dir(dir, sizeof dir);
    snprintf(scene, sizeof scene, "%s/far.pov", dir);
    FILE *f = fopen(scene, "w");
    CHECK(f != NULL);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(pov__generate(f, POV_GEN_FAR, 3, 64, &err), &err);
    CHECK_EQ(fclose(f), 0);
    for (int mode = 0; mode < 2; ++mode) {
        char out[320];
        snprintf(out, sizeof out, "%s/out%d", dir, mode);
        CHECK_EQ(mkdir(out, 0755), 0);
        job_spec s;
        small_spec(&s, "far");
        s.width = 320;
        s.height = 240;
        s.optimize = false;
        s.reference_povray = true;
        s.intersect_povray = mode == 1;
        job_pipeline_result res;
        job_pipeline_limits lim = {0, 0};
        CHECK_OK(run(&s, scene, out, NULL, lim, &res, &err), &err);
        CHECK(res.compared && res.pass);
        json_t *rep = json_loads(res.report_json, 0, NULL);
        json_t *cmp = json_object_get(rep, "comparison");
        json_t *ex = json_object_get(cmp, "explained");
        long long art =
            json_integer_value(json_object_get(json_object_get(ex, "artefacts"), "count"));
        printf("far, %s: raw %s, %lld artefacts\n", mode ? "povray" : "watertight",
               json_string_value(json_object_get(cmp, "raw_verdict")), art);
        CHECK_STR_EQ(json_string_value(json_object_get(rep, "verdict")), "PASS");
        CHECK_STR_EQ(
            json_string_value(json_object_get(json_object_get(rep, "render"), "intersect")),
            mode ? "povray" : "watertight");
        if (mode == 0) {
            CHECK_STR_EQ(json_string_value(json_object_get(cmp, "raw_verdict")), "FAIL");
            CHECK_GT(art, 100);
            CHECK(listed(&res, "class_artefact.png"));
        } else {
            CHECK_STR_EQ(json_string_value(json_object_get(cmp, "raw_verdict")), "PASS");
            CHECK(json_is_null(json_object_get(ex, "retraced_with")));
        }
        check_artifacts(&res, out);
        json_decref(rep);
        job_pipeline_result_release(&res);
        (void)bo_test_remove_tree(out);
    }
    (void)bo_test_remove_tree(dir);
}

/* The job does only what it needs: the built tree meets the target, no reference was
 * asked for, the only lights cast no shadows. */
static void test_phases_skipped_with_reasons(void) {
    char dir[300];
    fresh_dir(dir, sizeof dir);
    job_spec s;
    small_spec(&s, "render_no_shadow_lights");
    s.target_cost = 1e9;
    job_pipeline_result res;
    bo_error err;
    job_pipeline_limits lim = {0, 0};
    CHECK_OK(run(&s, SCENES "demo_gem_trio.pov", dir, NULL, lim, &res, &err), &err);
    json_t *rep = json_loads(res.report_json, 0, NULL);
    CHECK_STR_EQ(phase_status(rep, "optimizing"), "skipped");
    CHECK_CONTAINS(phase_reason(rep, "optimizing"), "already meets the target cost");
    CHECK_STR_EQ(phase_status(rep, "reference"), "skipped");
    CHECK_STR_EQ(phase_status(rep, "comparing"), "skipped");
    CHECK(json_is_null(json_object_get(rep, "optimizer")));
    CHECK_STR_EQ(json_string_value(json_object_get(rep, "verdict")), "not_compared");
    CHECK_EQ(res.n_artifacts, 4); /* image, preview, convergence, report */
    CHECK(!listed(&res, "reference.exr"));
    check_artifacts(&res, dir);
    json_decref(rep);
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);

    /* Collapse and optimization off: both skipped, each with its reason. */
    fresh_dir(dir, sizeof dir);
    small_spec(&s, "x");
    s.optimize = false;
    s.collapse = false;
    CHECK_OK(run(&s, SCENES "demo_gem_trio.pov", dir, NULL, lim, &res, &err), &err);
    rep = json_loads(res.report_json, 0, NULL);
    CHECK_CONTAINS(phase_reason(rep, "optimizing"), "optimize is off");
    CHECK_CONTAINS(phase_reason(rep, "collapsing"), "collapse is off");
    CHECK_DBL_EQ(res.sah_cost_before, res.sah_cost_after);
    json_decref(rep);
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);
}

static void test_no_shadow_casting_light(void) {
    char dir[300], scene[400];
    fresh_dir(dir, sizeof dir);
    snprintf(scene, sizeof scene, "%s/shadowless.pov", dir);
    FILE *f = fopen(scene, "w");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    fputs("camera { location <0, 1, -4> look_at <0, 0, 0> }\n"
          "light_source { <2, 4, -3> color rgb 1 shadowless }\n"
          "mesh { triangle { <-1, 0, 0>, <1, 0, 0>, <0, 1, 0> } }\n",
          f);
    fclose(f);
    job_spec s;
    small_spec(&s, "shadowless");
    job_pipeline_result res;
    bo_error err;
    job_pipeline_limits lim = {0, 0};
    CHECK_OK(run(&s, scene, dir, NULL, lim, &res, &err), &err);
    json_t *rep = json_loads(res.report_json, 0, NULL);
    CHECK_CONTAINS(phase_reason(rep, "rendering"), "no light casts shadows");
    json_t *r = json_object_get(rep, "render");
    CHECK_EQ(json_integer_value(json_object_get(r, "shadow_rays")), 0);
    CHECK_EQ(json_integer_value(json_object_get(r, "cache_tests")), 0);
    json_decref(rep);
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);
}

static void test_failures(void) {
    char dir[300], bad[400];
    fresh_dir(dir, sizeof dir);
    snprintf(bad, sizeof bad, "%s/bad.pov", dir);
    FILE *f = fopen(bad, "w");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    fputs("camera { location <0, 0, -3> look_at 0 }\nmesh { triangle { <0,0,0> <1,0,0> } }\n", f);
    fclose(f);
    job_spec s;
    small_spec(&s, "bad");
    job_pipeline_result res;
    bo_error err;
    job_pipeline_limits lim = {0, 0};
    CHECK_EQ(run(&s, bad, dir, NULL, lim, &res, &err), BO_ERR_PARSE);
    CHECK_STR_EQ(res.fail_reason, "parse_error");
    CHECK_EQ(err.line, 2);
    CHECK(err.column > 0);
    CHECK_CONTAINS(err.message, "bad.pov:2:");
    CHECK(res.report_json == NULL);
    job_pipeline_result_release(&res);
    remove(bad);

    lim.max_triangles = 10;
    CHECK_EQ(run(&s, SCENES "demo_gem_trio.pov", dir, NULL, lim, &res, &err), BO_ERR_LIMIT);
    CHECK_STR_EQ(res.fail_reason, "limit");
    CHECK_CONTAINS(err.message, "at most 10");
    job_pipeline_result_release(&res);

    lim.max_triangles = 0;
    lim.max_pixels = 1000;
    CHECK_EQ(run(&s, SCENES "demo_gem_trio.pov", dir, NULL, lim, &res, &err), BO_ERR_LIMIT);
    CHECK_STR_EQ(res.fail_reason, "limit");
    CHECK_CONTAINS(err.message, "3072 pixels");
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);
}

typedef struct hook_log {
    char phases[16][16]; /* distinct phases in call order */
    int n_phases;
    int n_samples;
    bool order_ok;
    double last_best, min_cost, last_progress;
    int cancel_after_samples; /* < 0: never */
    bool cancel_in_render;    /* cancel once the rendering phase has begun */
} hook_log;

/* Phases come in order, a long one possibly several times, with progress that never
 * goes back. */
static void on_phase(void *user, const char *name, double progress) {
    hook_log *h = user;
    bool repeat = h->n_phases > 0 && strcmp(h->phases[h->n_phases - 1], name) == 0;
    if (!repeat && h->n_phases < 16) {
        snprintf(h->phases[h->n_phases++], 16, "%s", name);
    }
    if (progress < h->last_progress || progress > 1.0) {
        h->order_ok = false;
    }
    h->last_progress = progress;
}

static void on_sample(void *user, double seconds, uint32_t batch, double cost, double best) {
    hook_log *h = user;
    if (h->n_samples == 0 || cost < h->min_cost) {
        h->min_cost = cost;
    }
    /* best_cost is the lowest cost so far, exactly. */
    if (best != h->min_cost || (h->n_samples > 0 && best > h->last_best) || seconds < 0) {
        h->order_ok = false;
    }
    h->last_best = best;
    h->n_samples++;
    (void)batch;
}

static bool on_cancel(void *user) {
    hook_log *h = user;
    bool rendering = h->n_phases > 0 && strcmp(h->phases[h->n_phases - 1], "rendering") == 0;
    return (h->cancel_after_samples >= 0 && h->n_samples >= h->cancel_after_samples) ||
           (h->cancel_in_render && rendering);
}

static void test_hooks_cancel_and_timeout(void) {
    char dir[300];
    fresh_dir(dir, sizeof dir);
    job_spec s;
    small_spec(&s, "torus");
    hook_log h;
    memset(&h, 0, sizeof h);
    h.order_ok = true;
    h.cancel_after_samples = -1;
    job_pipeline_hooks hooks = {&h, on_phase, on_sample, on_cancel};
    job_pipeline_result res;
    bo_error err;
    job_pipeline_limits lim = {0, 0};
    CHECK_OK(run(&s, SCENES "demo_smooth_torus.pov", dir, &hooks, lim, &res, &err), &err);
    CHECK(h.order_ok);
    CHECK(h.n_samples >= 2);
    CHECK_EQ(h.n_phases, 7); /* reference and comparing are skipped: no phase call */
    CHECK(h.last_best > 0);
    CHECK_STR_EQ(h.phases[0], "parsing");
    CHECK_STR_EQ(h.phases[2], "optimizing");
    CHECK_STR_EQ(h.phases[h.n_phases - 1], "reporting");
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);

    /* Cancel from inside the optimizer: stops there, reason canceled, no report. */
    fresh_dir(dir, sizeof dir);
    memset(&h, 0, sizeof h);
    h.order_ok = true;
    h.cancel_after_samples = 3;
    s.converge = 0;
    s.time_limit = 60;
    CHECK_EQ(run(&s, SCENES "demo_smooth_torus.pov", dir, &hooks, lim, &res, &err),
             BO_ERR_CANCELLED);
    CHECK_STR_EQ(res.fail_reason, "canceled");
    CHECK_STR_EQ(h.phases[h.n_phases - 1], "optimizing");
    CHECK(res.report_json == NULL);
    job_pipeline_result_release(&res);

    /* The wall limit passes while the optimizer has no other stop: timeout. */
    s.wall_seconds = 0.3;
    double t0 = (double)time(NULL);
    CHECK_EQ(run(&s, SCENES "demo_smooth_torus.pov", dir, NULL, lim, &res, &err), BO_ERR_LIMIT);
    CHECK_STR_EQ(res.fail_reason, "timeout");
    CHECK_CONTAINS(err.message, "wall-time limit of 0.3 s");
    CHECK((double)time(NULL) - t0 < 10);
    job_pipeline_result_release(&res);

    /* A large render stops within a block of a cancel, and of the wall limit. */
    s.optimize = false;
    s.wall_seconds = 600;
    s.width = 4096;
    s.height = 3072;
    memset(&h, 0, sizeof h);
    h.order_ok = true;
    h.cancel_after_samples = -1;
    h.cancel_in_render = true;
    double c0 = now();
    CHECK_EQ(run(&s, SCENES "demo_smooth_torus.pov", dir, &hooks, lim, &res, &err),
             BO_ERR_CANCELLED);
    CHECK_STR_EQ(res.fail_reason, "canceled");
    CHECK_STR_EQ(h.phases[h.n_phases - 1], "rendering");
    double cancel_seconds = now() - c0;
    job_pipeline_result_release(&res);
    s.wall_seconds = 0.3;
    c0 = now();
    CHECK_EQ(run(&s, SCENES "demo_smooth_torus.pov", dir, NULL, lim, &res, &err), BO_ERR_LIMIT);
    CHECK_STR_EQ(res.fail_reason, "timeout");
    CHECK_CONTAINS(err.message, "during rendering");
    double timeout_seconds = now() - c0;
    job_pipeline_result_release(&res);
    /* The full render for comparison: both stops must come well before its end. */
    s.wall_seconds = 600;
    c0 = now();
    CHECK_OK(run(&s, SCENES "demo_smooth_torus.pov", dir, NULL, lim, &res, &err), &err);
    double full_seconds = now() - c0;
    job_pipeline_result_release(&res);
    CHECK_DBL_LT(cancel_seconds, 0.5 * full_seconds);
    CHECK_DBL_LT(timeout_seconds, 0.5 * full_seconds + 0.3);
    (void)bo_test_remove_tree(dir);
}

static void test_mesh_file_framed(void) {
    char dir[300];
    fresh_dir(dir, sizeof dir);
    job_spec s;
    small_spec(&s, "bunny");
    job_pipeline_result res;
    bo_error err;
    job_pipeline_limits lim = {0, 0};
    CHECK_OK(run(&s, SCENES "bunny_npm.obj.gz", dir, NULL, lim, &res, &err), &err);
    CHECK_EQ(res.triangles, 3674);
    char scene[400];
    snprintf(scene, sizeof scene, "%s/scene.pov", dir);
    CHECK(access(scene, R_OK) == 0);
    CHECK_DBL_LE(res.sah_cost_after, res.sah_cost_before);
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);
}

typedef struct thread_job {
    char dir[300];
    job_pipeline_result res;
    bo_status st;
} thread_job;

static void *thread_main(void *arg) {
    thread_job *t = arg;
    job_spec s;
    small_spec(&s, "gems");
    s.threads = 1;
    bo_error err;
    job_pipeline_limits lim = {0, 0};
    t->st = run(&s, SCENES "demo_gem_trio.pov", t->dir, NULL, lim, &t->res, &err);
    return NULL;
}

static void test_two_threads(void) {
    thread_job t[2];
    pthread_t th[2];
    for (int i = 0; i < 2; ++i) {
        memset(&t[i], 0, sizeof t[i]);
        fresh_dir(t[i].dir, sizeof t[i].dir);
        CHECK_EQ(pthread_create(&th[i], NULL, thread_main, &t[i]), 0);
    }
    for (int i = 0; i < 2; ++i) {
        pthread_join(th[i], NULL);
        CHECK_EQ(t[i].st, BO_OK);
    }
    /* Same scene, same spec: the same image, bit for bit. */
    CHECK_STR_EQ(t[0].res.artifacts[0].name, "image.exr");
    CHECK_STR_EQ(t[0].res.artifacts[0].sha256, t[1].res.artifacts[0].sha256);
    for (int i = 0; i < 2; ++i) {
        job_pipeline_result_release(&t[i].res);
        (void)bo_test_remove_tree(t[i].dir);
    }
}

/* Artifacts are compared by SHA-256, so the same job gives the same bytes whenever it
 * runs: no write time in the EXR (OpenImageIO would add one, to the second). */
static void test_same_bytes_a_second_later(void) {
    job_pipeline_result res[2];
    char dir[2][300];
    for (int i = 0; i < 2; ++i) {
        if (i == 1) {
            struct timespec nap = {1, 100 * 1000 * 1000};
            nanosleep(&nap, NULL);
        }
        fresh_dir(dir[i], sizeof dir[i]);
        job_spec s;
        small_spec(&s, "gems");
        s.optimize = false;
        bo_error err;
        bo_error_clear(&err);
        job_pipeline_limits lim = {0, 0};
        CHECK_OK(run(&s, SCENES "demo_gem_trio.pov", dir[i], NULL, lim, &res[i], &err), &err);
    }
    CHECK_STR_EQ(res[0].artifacts[0].name, "image.exr");
    CHECK_STR_EQ(res[0].artifacts[0].sha256, res[1].artifacts[0].sha256);
    for (int i = 0; i < 2; ++i) {
        job_pipeline_result_release(&res[i]);
        (void)bo_test_remove_tree(dir[i]);
    }
}

int main(int argc, char **argv) {
    snprintf(tmp_root, sizeof tmp_root, "/tmp/bo_pipeline_XXXXXX");
    if (mkdtemp(tmp_root) == NULL) {
        fprintf(stderr, "mkdtemp: %s\n", strerror(errno));
        return 1;
    }
    const bo_test_case cases[] = {
        BO_TEST(test_full_with_reference),
        BO_TEST(test_far_scene_explained),
        BO_TEST(test_phases_skipped_with_reasons),
        BO_TEST(test_no_shadow_casting_light),
        BO_TEST(test_failures),
        BO_TEST(test_hooks_cancel_and_timeout),
        BO_TEST(test_mesh_file_framed),
        BO_TEST(test_two_threads),
        BO_TEST(test_same_bytes_a_second_later),
    };
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    rmdir(tmp_root);
    if (rc == 0 && povray_missing) {
        rc = bo_test_without_povray("test_full_with_reference");
    }
    return rc;
}
