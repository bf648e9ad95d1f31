/* A job that asks for its tree (artifacts.bvh_bin) publishes bvh.bin, listed with the
 * other artifacts; read back over the job's scene (jobs/bvh_io.h) it is the tree the image
 * was traced with: its SAH cost is the report's for that tree, and its header carries the
 * job's builder, costs and leaf policy. A job that does not ask writes no bvh.bin. The
 * spec field parses from JSON and from a query parameter and is in the canonical form.
 * No POV-Ray needed: the jobs ask for no reference. */
#include "check.h"
#include "jobs/bvh_io.h"
#include "jobs/job_pipeline.h"
#include "scene_load.h"
#include "temp_tree.h"

#include <dirent.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define SCENE BO_SOURCE_DIR "/scenes/files/a_flat_mesh2_shadows.pov"

static char tmp_root[256];

static const job_pipeline_artifact *find_artifact(const job_pipeline_result *res,
                                                  const char *name) {
    for (size_t i = 0; i < res->n_artifacts; ++i) {
        if (strcmp(res->artifacts[i].name, name) == 0) {
            return &res->artifacts[i];
        }
    }
    return NULL;
}

static void run_job(const job_spec *spec, const char *dir, job_pipeline_result *res) {
    CHECK_EQ(mkdir(dir, 0755), 0);
    job_pipeline_input in;
    memset(&in, 0, sizeof in);
    in.spec = spec;
    in.scene_path = SCENE;
    in.out_dir = dir;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_pipeline_run(&in, NULL, res, &err), &err);
}

static void small_spec(job_spec *s) {
    job_spec_defaults(s);
    snprintf(s->scene, sizeof s->scene, "a_flat_mesh2_shadows");
    s->width = 48;
    s->height = 36;
    s->threads = 1;
    s->time_limit = 0.3;
    s->max_batches = 20;
}

/* The tree in bvh.bin against the job's report. */
static void check_tree_file(const char *path, const job_spec *spec, const char *report_text) {
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job__scene_load_mesh(SCENE, NULL, &m, &err), &err);
    bvh_tree *tree = NULL;
    bvh_file_info info;
    CHECK_OK(job_bvh_read_file(path, m, &tree, &info, &err), &err);
    if (tree == NULL) {
        mesh_destroy(m);
        return;
    }
    CHECK_EQ(info.meta.builder, (uint32_t)spec->builder);
    CHECK_EQ(info.meta.collapsed, spec->collapse);
    CHECK_EQ(info.meta.max_leaf_size, spec->collapse ? spec->max_leaf : 1);
    CHECK_DBL_EQ(info.meta.cost.ct, spec->cost.ct);
    CHECK_DBL_EQ(info.meta.cost.ci, spec->cost.ci);
    CHECK_DBL_EQ(info.sah_cost, bvh_cost_sah(tree, &spec->cost));
    json_error_t jerr;
    json_t *rep = json_loads(report_text, 0, &jerr);
    CHECK(rep != NULL);
    json_t *rays = json_object_get(rep, "rays");
    const char *used = json_string_value(json_object_get(rays, "tree_used"));
    CHECK(used != NULL);
    if (used != NULL) {
        CHECK_EQ(info.meta.optimized, spec->optimize && strcmp(used, "optimized") == 0);
        json_t *t = json_object_get(json_object_get(rays, "trees"), used);
        double sah = json_number_value(json_object_get(t, "sah_cost"));
        CHECK_NEAR(info.sah_cost, sah, 1e-12 * sah);
    }
    json_decref(rep);
    bvh_destroy(tree);
    mesh_destroy(m);
}

static void test_job_writes_tree(void) {
    const bool collapse[2] = {true, false};
    for (int k = 0; k < 2; ++k) {
        job_spec spec;
        small_spec(&spec);
        spec.artifact_bvh = true;
        spec.collapse = collapse[k];
        char dir[300];
        snprintf(dir, sizeof dir, "%s/with%d", tmp_root, k);
        job_pipeline_result res;
        run_job(&spec, dir, &res);
        const job_pipeline_artifact *a = find_artifact(&res, "bvh.bin");
        CHECK(a != NULL);
        if (a != NULL && res.report_json != NULL) {
            struct stat sb;
            CHECK_EQ(stat(a->path, &sb), 0);
            CHECK_EQ((int64_t)sb.st_size, a->bytes);
            check_tree_file(a->path, &spec, res.report_json);
        }
        char tmp[400];
        snprintf(tmp, sizeof tmp, "%s/bvh.bin.tmp", dir);
        CHECK(access(tmp, F_OK) != 0); /* published whole, no temp left */
        job_pipeline_result_release(&res);
        (void)bo_test_remove_tree(dir);
    }
}

static void test_job_default_writes_no_tree(void) {
    job_spec spec;
    small_spec(&spec);
    spec.optimize = false;
    char dir[300];
    snprintf(dir, sizeof dir, "%s/without", tmp_root);
    job_pipeline_result res;
    run_job(&spec, dir, &res);
    CHECK(find_artifact(&res, "image.exr") != NULL);
    CHECK(find_artifact(&res, "bvh.bin") == NULL);
    char path[400];
    snprintf(path, sizeof path, "%s/bvh.bin", dir);
    CHECK(access(path, F_OK) != 0);
    job_pipeline_result_release(&res);
    (void)bo_test_remove_tree(dir);
}

static void test_spec_field(void) {
    job_spec s;
    bo_error err;
    bo_error_clear(&err);
    const char *json = "{\"scene\":\"a\",\"artifacts\":{\"bvh_bin\":true}}";
    CHECK_OK(job_spec_from_json(json, strlen(json), &s, &err), &err);
    CHECK(s.artifact_bvh);
    char *text = job_spec_to_json(&s);
    CHECK(text != NULL);
    CHECK_CONTAINS(text, "\"artifacts\":{\"bvh_bin\":true}");
    free(text);
    job_spec_defaults(&s);
    CHECK(!s.artifact_bvh);
    CHECK_OK(job_spec_set(&s, "bvh_bin", "true", &err), &err);
    CHECK(s.artifact_bvh);
    bo_error_clear(&err);
    CHECK_EQ(job_spec_set(&s, "bvh_bin", "yes", &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "artifacts.bvh_bin");
    const char *bad = "{\"scene\":\"a\",\"artifacts\":{\"bvh_bin\":1}}";
    bo_error_clear(&err);
    CHECK_EQ(job_spec_from_json(bad, strlen(bad), &s, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "artifacts.bvh_bin");
}

int main(int argc, char **argv) {
    const char *base = getenv("TMPDIR");
    snprintf(tmp_root, sizeof tmp_root, "%s/bo_job_bvh_XXXXXX", base && *base ? base : "/tmp");
    if (mkdtemp(tmp_root) == NULL) {
        perror("mkdtemp");
        return 1;
    }
    static const bo_test_case cases[] = {BO_TEST(test_job_writes_tree),
                                         BO_TEST(test_job_default_writes_no_tree),
                                         BO_TEST(test_spec_field)};
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    rmdir(tmp_root);
    return rc;
}
