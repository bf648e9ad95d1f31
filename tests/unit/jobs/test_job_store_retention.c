/* The job store's retention queries (jobs/job_store_retention.h) on either back end: which
 * ended jobs still hold files, oldest first; the mark that their files are gone (artifact
 * records forgotten, the job row kept, idempotent, refused while the job runs); whether a
 * kept job still names an uploaded scene. Without options on SQLite; with
 * --store-url-file FILE on the PostgreSQL cluster that file names (store_test_db.h). */
#include "check.h"
#include "jobs/job_store.h"
#include "jobs/job_store_retention.h"
#include "store_test_db.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#define SHA "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef"

static job_store *open_fresh(void) {
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open(fresh_db(), NULL, &s, &err), &err);
    if (!s) {
        abort();
    }
    return s;
}

static void submit_scene(job_store *s, const char *scene, char id[JOB_ID_SIZE]) {
    char spec[160];
    snprintf(spec, sizeof spec, "{\"scene\":\"%s\",\"render\":{\"width\":8}}", scene);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_submit(s, spec, 50, NULL, NULL, 0, id, NULL, &err), &err);
}

/* Claims the next job (it must be want) and ends it as final with one artifact. */
static void run_to(job_store *s, const char *want, job_state final) {
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_claim(s, &r, &err), &err);
    CHECK(r != NULL && strcmp(r->id, want) == 0);
    job_artifact_record art = {
        .name = "report.json", .path = "/d/report.json", .bytes = 3, .sha256 = SHA};
    CHECK_OK(job_store_finish_with_artifacts(
                 s, want, final, final == JOB_STATE_FAILED ? "timeout" : NULL, &art, 1, &err),
             &err);
    job_record_free(r);
}

static void sleep_ms(long ms) {
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static int64_t updated_at(job_store *s, const char *id) {
    job_record *r = NULL;
    int64_t t = job_store_get(s, id, &r, NULL) == BO_OK ? r->updated_at : -1;
    job_record_free(r);
    return t;
}

/* Ended jobs only, oldest end first, not yet expired, before the cut-off, at most limit. */
static void test_list_expirable(void) {
    job_store *s = open_fresh();
    char a[JOB_ID_SIZE], b[JOB_ID_SIZE], c[JOB_ID_SIZE], queued[JOB_ID_SIZE];
    char running[JOB_ID_SIZE];
    submit_scene(s, "s1", a);
    submit_scene(s, "s1", b);
    submit_scene(s, "s2", c);
    submit_scene(s, "s3", running);
    submit_scene(s, "s3", queued);
    /* Ended in the order c, a, b (a few ms apart: the order is by the end's time). */
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_claim(s, &r, &err), &err); /* a */
    job_record_free(r);
    CHECK_OK(job_store_claim(s, &r, &err), &err); /* b */
    job_record_free(r);
    CHECK_OK(job_store_claim(s, &r, &err), &err); /* c */
    job_record_free(r);
    CHECK_OK(job_store_claim(s, &r, &err), &err); /* running: stays running */
    CHECK(r != NULL && strcmp(r->id, running) == 0);
    job_record_free(r);
    CHECK_OK(job_store_finish(s, c, JOB_STATE_CANCELED, NULL, &err), &err);
    sleep_ms(5);
    CHECK_OK(job_store_finish(s, a, JOB_STATE_FAILED, "timeout", &err), &err);
    sleep_ms(5);
    CHECK_OK(job_store_finish(s, b, JOB_STATE_SUCCEEDED, NULL, &err), &err);

    job_record *recs = NULL;
    size_t n = 0;
    CHECK_OK(job_store_list_expirable(s, INT64_MAX, 10, &recs, &n, &err), &err);
    CHECK_EQ(n, 3);
    if (n == 3) {
        CHECK_STR_EQ(recs[0].id, c);
        CHECK_STR_EQ(recs[1].id, a);
        CHECK_STR_EQ(recs[2].id, b);
    }
    job_record_array_free(recs, n);
    /* The cut-off: only those that ended before a's end + 1 ms... */
    CHECK_OK(job_store_list_expirable(s, updated_at(s, a) + 1, 10, &recs, &n, &err), &err);
    CHECK_EQ(n, 2);
    job_record_array_free(recs, n);
    /* ... and the limit. */
    CHECK_OK(job_store_list_expirable(s, INT64_MAX, 1, &recs, &n, &err), &err);
    CHECK_EQ(n, 1);
    if (n == 1) {
        CHECK_STR_EQ(recs[0].id, c);
    }
    job_record_array_free(recs, n);
    CHECK_EQ(job_store_list_expirable(s, INT64_MAX, 0, &recs, &n, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_list_expirable(s, INT64_MAX, 1001, &recs, &n, NULL), BO_ERR_INVALID_ARG);
    job_store_close(s);
}

/* The mark: refused while the job runs, then records forgotten and the row kept;
 * marking again changes nothing. */
static void test_expire_artifacts(void) {
    job_store *s = open_fresh();
    char id[JOB_ID_SIZE], other[JOB_ID_SIZE];
    submit_scene(s, "s1", id);
    submit_scene(s, "s1", other);
    bo_error err;
    bo_error_clear(&err);
    job_record *r = NULL;
    CHECK_OK(job_store_claim(s, &r, &err), &err);
    CHECK(r != NULL && strcmp(r->id, id) == 0);
    job_record_free(r);
    job_state state = JOB_STATE_QUEUED;
    CHECK_EQ(job_store_expire_artifacts(s, id, &state, NULL), BO_ERR_CONFLICT);
    CHECK_EQ(state, JOB_STATE_RUNNING);
    CHECK_EQ(job_store_expire_artifacts(s, other, &state, NULL), BO_ERR_CONFLICT);
    CHECK_EQ(state, JOB_STATE_QUEUED);
    job_artifact_record art = {
        .name = "image.exr", .path = "/d/image.exr", .bytes = 10, .sha256 = SHA};
    CHECK_OK(job_store_finish_with_artifacts(s, id, JOB_STATE_SUCCEEDED, NULL, &art, 1, &err),
             &err);
    CHECK_OK(job_store_get(s, id, &r, &err), &err);
    int64_t version = r ? r->version : 0, updated = r ? r->updated_at : 0;
    CHECK(r != NULL && !r->artifacts_expired);
    job_record_free(r);
    bool expired = true;
    CHECK_OK(job_store_is_expired(s, id, &expired, &err), &err);
    CHECK(!expired);

    sleep_ms(3);
    CHECK_OK(job_store_expire_artifacts(s, id, &state, &err), &err);
    CHECK_EQ(state, JOB_STATE_SUCCEEDED);
    CHECK_OK(job_store_is_expired(s, id, &expired, &err), &err);
    CHECK(expired);
    CHECK_OK(job_store_get(s, id, &r, &err), &err);
    if (r) {
        CHECK(r->artifacts_expired);
        CHECK_EQ(r->state, JOB_STATE_SUCCEEDED); /* the row stays as it was */
        CHECK_EQ(r->version, version + 1);
        CHECK_EQ(r->updated_at, updated); /* the end's time, which retention goes by */
    }
    job_record_free(r);
    job_artifact *arts = NULL;
    size_t n = 9;
    CHECK_OK(job_store_list_artifacts(s, id, &arts, &n, &err), &err);
    CHECK_EQ(n, 0);
    job_artifact_array_free(arts, n);
    job_artifact one;
    CHECK_EQ(job_store_get_artifact(s, id, "image.exr", &one, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(db_count("SELECT count(*) FROM artifacts"), 0); /* gone from the tables too */
    CHECK_EQ(db_count("SELECT count(*) FROM jobs"), 2);
    job_record *recs = NULL;
    CHECK_OK(job_store_list_expirable(s, INT64_MAX, 10, &recs, &n, &err), &err);
    CHECK_EQ(n, 0); /* an expired job is not listed again */
    job_record_array_free(recs, n);

    CHECK_OK(job_store_expire_artifacts(s, id, NULL, &err), &err); /* again: a no-op */
    CHECK_OK(job_store_get(s, id, &r, &err), &err);
    CHECK(r != NULL && r->version == version + 1);
    job_record_free(r);

    CHECK_EQ(job_store_expire_artifacts(s, "0123456789abcdef", NULL, NULL), BO_ERR_NOT_FOUND);
    CHECK_EQ(job_store_expire_artifacts(s, "../../etc/passwd", NULL, NULL), BO_ERR_INVALID_ARG);
    CHECK_EQ(job_store_is_expired(s, "0123456789abcdef", &expired, NULL), BO_ERR_NOT_FOUND);
    job_store_close(s);
}

/* A scene is in use while a job naming it keeps its files: queued, running, ended and
 * kept; not once every such job's files are gone. */
static void test_scene_in_use(void) {
    job_store *s = open_fresh();
    char a[JOB_ID_SIZE], b[JOB_ID_SIZE];
    submit_scene(s, "up_1", a);
    submit_scene(s, "up_2", b);
    bool used = false;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_scene_in_use(s, "up_1", &used, &err), &err);
    CHECK(used); /* queued */
    CHECK_OK(job_store_scene_in_use(s, "up_3", &used, &err), &err);
    CHECK(!used);
    CHECK_OK(job_store_scene_in_use(s, "up_", &used, &err), &err);
    CHECK(!used); /* the whole name, not a prefix */
    run_to(s, a, JOB_STATE_SUCCEEDED);
    CHECK_OK(job_store_scene_in_use(s, "up_1", &used, &err), &err);
    CHECK(used); /* ended, files kept */
    CHECK_OK(job_store_expire_artifacts(s, a, NULL, &err), &err);
    CHECK_OK(job_store_scene_in_use(s, "up_1", &used, &err), &err);
    CHECK(!used);
    CHECK_OK(job_store_scene_in_use(s, "up_2", &used, &err), &err);
    CHECK(used);
    job_store_close(s);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_list_expirable),
        BO_TEST(test_expire_artifacts),
        BO_TEST(test_scene_in_use),
    };
    return store_test_main(argc, argv, cases, sizeof cases / sizeof cases[0], NULL, 0, NULL, 0);
}
