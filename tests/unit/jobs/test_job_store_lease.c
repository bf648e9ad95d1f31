/* Leases and recovery in the job store (jobs/job_store.h) on either back end: attempts
 * counted on crash recovery but not on a drain; between two nodes on one queue, only the
 * lease's owner reports or finishes, a lease that ran out is requeued and claimed by the
 * other node (or by another connection of the same node: a lease is one claim), a restarted node
 * takes back its own jobs, a drain gives back only its own, used-up attempts fail the job, and
 * renewal keeps a node's leases alive; a node's lock (job_store_lock_node) is held by one
 * connection at a time and dies with its process. Without options on a temp SQLite file; with
 * --store-url-file FILE on the PostgreSQL database that FILE names (store_test_db.h). */
#include "check.h"
#include "jobs/job_store.h"
#include "store_test_db.h"
#include "store_test_util.h"

#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* Recovery in-process: attempts are counted on crash recovery, not on drain, and a job
 * whose attempts are used up fails with reason "crash". */
static void test_recover_attempts(void) {
    const char *path = fresh_db();
    job_store_options opts;
    job_store_options_defaults(&opts);
    opts.max_attempts = 2;
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open(path, &opts, &s, &err), &err);
    if (!s) {
        return;
    }
    char a[JOB_ID_SIZE], b[JOB_ID_SIZE], c[JOB_ID_SIZE], got[JOB_ID_SIZE];
    job_state now;
    submit(s, 90, a);
    submit(s, 50, b);
    submit(s, 10, c);
    claim(s, got);
    claim(s, got);
    CHECK_OK(job_store_cancel(s, b, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);

    /* Drain: a back to queued, attempt not counted; b (cancel requested) canceled. */
    size_t n_req = 99, n_fail = 99, n_canc = 99;
    CHECK_OK(job_store_requeue_running(s, &n_req, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(state_of(s, a), JOB_STATE_QUEUED);
    CHECK_EQ(state_of(s, b), JOB_STATE_CANCELED);
    job_record *r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    CHECK_EQ(r ? r->attempt : -1, 1);
    job_record_free(r);

    /* Crash 1: a requeued with attempt 2. c stays queued, untouched. */
    claim(s, got);
    CHECK_STR_EQ(got, a);
    CHECK_OK(job_store_set_progress(s, a, "rendering", 0.5, &err), &err);
    CHECK_OK(job_store_recover(s, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 0);
    r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    if (r) {
        CHECK_EQ(r->state, JOB_STATE_QUEUED);
        CHECK_EQ(r->attempt, 2);
        CHECK(r->phase == NULL);
        CHECK_DBL_EQ(r->progress, 0.0);
    }
    job_record_free(r);
    CHECK_EQ(state_of(s, c), JOB_STATE_QUEUED);

    /* Crash 2: attempts used up, a fails with reason crash. */
    claim(s, got);
    CHECK_STR_EQ(got, a);
    CHECK_OK(job_store_recover(s, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 0);
    CHECK_EQ(n_fail, 1);
    r = NULL;
    CHECK_OK(job_store_get(s, a, &r, &err), &err);
    if (r) {
        CHECK_EQ(r->state, JOB_STATE_FAILED);
        CHECK_STR_EQ(r->reason, "crash");
        CHECK_EQ(r->attempt, 2);
    }
    job_record_free(r);

    /* Nothing running: recovery changes nothing. */
    CHECK_OK(job_store_recover(s, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req + n_fail + n_canc, 0);
    job_store_close(s);
}

/* Leases between two nodes, "a" and "b", on one queue. LEASE_MS is short so that a lease
 * runs out within the test; the waits are LEASE_MS plus a margin. */
#define LEASE_MS 300

static job_store *open_node(const char *loc, const char *node, int lease_ms, int max_attempts) {
    job_store_options opts;
    job_store_options_defaults(&opts);
    (void)snprintf(opts.node, sizeof opts.node, "%s", node);
    opts.lease_ms = lease_ms;
    opts.max_attempts = max_attempts;
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_open(loc, &opts, &s, &err), &err);
    if (!s) {
        abort();
    }
    return s;
}

static void wait_past_lease(void) {
    sleep_ms(LEASE_MS + 150);
}

static int64_t wall_ms(void) {
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

/* The record of id (CHECKs that it reads; abort when it does not, nothing to test then). */
static job_record *get_rec(job_store *s, const char *id) {
    job_record *r = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_get(s, id, &r, &err), &err);
    if (!r) {
        abort();
    }
    return r;
}

/* Only the lease's owner reports, renews or finishes; after the lease runs out the job is
 * requeued (attempt + 1), the other node claims it, and the first owner's late finish is
 * refused: the job succeeds exactly once. */
static void test_lease_conflicts(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", LEASE_MS, 3);
    job_store *b = open_node(loc, "b", LEASE_MS, 3);
    CHECK(strncmp(job_store_owner(a), "a/", 2) == 0);
    CHECK(strncmp(job_store_owner(b), "b/", 2) == 0);
    char id[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 50, id);
    int64_t before = wall_ms();
    claim(a, got);
    CHECK_STR_EQ(got, id);
    job_record *r = get_rec(b, id);
    CHECK_STR_EQ(r->owner, job_store_owner(a));
    CHECK_GE(r->lease_until, before + LEASE_MS);
    CHECK_LE(r->lease_until, wall_ms() + LEASE_MS);
    CHECK_EQ(r->attempt, 1);
    int64_t v = r->version;
    job_record_free(r);

    bo_error err;
    bo_error_clear(&err);
    job_state st = JOB_STATE_QUEUED;
    CHECK_OK(job_store_heartbeat(a, id, &st, &err), &err);
    CHECK_EQ(st, JOB_STATE_RUNNING);
    CHECK_EQ(version_of(a, id), v); /* a heartbeat is not a change */
    bo_error_clear(&err);
    CHECK_EQ(job_store_heartbeat(b, id, &st, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "another owner's lease");
    bo_error_clear(&err);
    CHECK_EQ(job_store_set_progress(b, id, "rendering", 0.5, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "lease");
    bo_error_clear(&err);
    CHECK_EQ(job_store_finish(b, id, JOB_STATE_SUCCEEDED, NULL, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "lease");
    CHECK_EQ(state_of(a, id), JOB_STATE_RUNNING);
    CHECK_EQ(version_of(a, id), v); /* refused changes change nothing */
    CHECK_OK(job_store_set_progress(a, id, "rendering", 0.5, &err), &err);

    /* Renewed just now: nothing has run out. */
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req + n_fail + n_canc, 0);
    CHECK_EQ(state_of(a, id), JOB_STATE_RUNNING);

    wait_past_lease();
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 0);
    r = get_rec(a, id);
    CHECK_EQ(r->state, JOB_STATE_QUEUED);
    CHECK_EQ(r->attempt, 2);
    CHECK(r->owner == NULL);
    CHECK_EQ(r->lease_until, 0);
    CHECK(r->phase == NULL);
    job_record_free(r);
    CHECK_EQ(job_store_heartbeat(a, id, &st, NULL), BO_ERR_CONFLICT); /* a's lease is gone */

    claim(b, got);
    CHECK_STR_EQ(got, id);
    bo_error_clear(&err);
    CHECK_EQ(job_store_finish(a, id, JOB_STATE_SUCCEEDED, NULL, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "another owner's lease");
    CHECK_EQ(job_store_set_progress(a, id, "rendering", 0.9, NULL), BO_ERR_CONFLICT);
    bo_error_clear(&err);
    CHECK_OK(job_store_finish(b, id, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    CHECK_EQ(job_store_finish(a, id, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_CONFLICT);
    uint64_t counts[JOB_STATE_COUNT];
    CHECK_OK(job_store_count_by_state(a, counts, &err), &err);
    CHECK_EQ(counts[JOB_STATE_SUCCEEDED], 1);
    CHECK_EQ(counts[JOB_STATE_RUNNING], 0);
    r = get_rec(a, id);
    CHECK_EQ(r->state, JOB_STATE_SUCCEEDED);
    CHECK_STR_EQ(r->owner, job_store_owner(b)); /* who ran it */
    CHECK_EQ(r->lease_until, 0);
    job_record_free(r);
    job_store_close(b);
    job_store_close(a);
}

/* A lease is one claim, not one owner: two connections of one node (two workers of one
 * daemon, the same owner string) where the first's lease ran out and the second claimed
 * the job again. The first, stale run is refused everything (heartbeat, progress, an
 * artifact, finish), whatever its owner; the second finishes; the job succeeds once. */
static void test_lease_same_owner_claims_again(void) {
    const char *loc = fresh_db();
    job_store *w1 = open_node(loc, "a", LEASE_MS, 3);
    job_store *w2 = open_node(loc, "a", LEASE_MS, 3);
    CHECK_STR_EQ(job_store_owner(w1), job_store_owner(w2));
    char id[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(w1, 50, id);
    claim(w1, got);
    CHECK_STR_EQ(got, id);
    wait_past_lease();
    bo_error err;
    bo_error_clear(&err);
    size_t n_req = 0;
    CHECK_OK(job_store_requeue_expired(w2, &n_req, NULL, NULL, &err), &err);
    CHECK_EQ(n_req, 1);
    claim(w2, got);
    CHECK_STR_EQ(got, id);
    job_record *r = get_rec(w2, id);
    CHECK_EQ(r->attempt, 2);
    int64_t v = r->version;
    job_record_free(r);

    job_state st = JOB_STATE_QUEUED;
    bo_error_clear(&err);
    CHECK_EQ(job_store_heartbeat(w1, id, &st, &err), BO_ERR_CONFLICT);
    CHECK_EQ(job_store_set_progress(w1, id, "rendering", 0.5, NULL), BO_ERR_CONFLICT);
    static const char sha[] = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
    CHECK_EQ(job_store_add_artifact(w1, id, "image.exr", "/stale/image.exr", 1, sha, NULL),
             BO_ERR_CONFLICT);
    job_artifact_record art = {
        .name = "image.exr", .path = "/stale/image.exr", .bytes = 1, .sha256 = sha};
    CHECK_EQ(job_store_finish_with_artifacts(w1, id, JOB_STATE_SUCCEEDED, NULL, &art, 1, NULL),
             BO_ERR_CONFLICT);
    CHECK_EQ(version_of(w2, id), v); /* none of it changed the job */
    job_artifact *arts = NULL;
    size_t n = 9;
    CHECK_OK(job_store_list_artifacts(w2, id, &arts, &n, &err), &err);
    CHECK_EQ(n, 0);
    job_artifact_array_free(arts, n);

    CHECK_OK(job_store_heartbeat(w2, id, &st, &err), &err);
    CHECK_OK(job_store_add_artifact(w2, id, "image.exr", "/run2/image.exr", 1, sha, &err), &err);
    CHECK_OK(job_store_finish(w2, id, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    CHECK_EQ(job_store_finish(w1, id, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_CONFLICT);
    job_artifact one;
    CHECK_OK(job_store_get_artifact(w2, id, "image.exr", &one, &err), &err);
    CHECK_STR_EQ(one.path, "/run2/image.exr");
    job_artifact_clear(&one);
    job_store_close(w2);
    job_store_close(w1);
}

/* Start-up recovery of a restarted node: a new store of node "a" (the same owner prefix
 * "a/" as the store that claimed; a new process would also have a new instance id) takes
 * the jobs node a held, whether or not their lease ran out, and leaves node b's alone. */
static void test_lease_recover_restarted_node(void) {
    const char *loc = fresh_db();
    job_store *a1 = open_node(loc, "a", 60000, 3);
    job_store *b = open_node(loc, "b", 60000, 3);
    char x[JOB_ID_SIZE], y[JOB_ID_SIZE], z[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a1, 90, x);
    submit(a1, 80, z);
    submit(a1, 10, y);
    claim(a1, got);
    CHECK_STR_EQ(got, x);
    claim(a1, got);
    CHECK_STR_EQ(got, z);
    claim(b, got);
    CHECK_STR_EQ(got, y);
    bo_error err;
    bo_error_clear(&err);
    job_state now;
    CHECK_OK(job_store_cancel(b, z, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);

    job_store *a2 = open_node(loc, "a", 60000, 3);
    CHECK(strncmp(job_store_owner(a2), "a/", 2) == 0);
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(a2, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req + n_fail + n_canc, 0); /* no lease ran out */
    CHECK_OK(job_store_recover(a2, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 1);
    job_record *r = get_rec(b, x);
    CHECK_EQ(r->state, JOB_STATE_QUEUED);
    CHECK_EQ(r->attempt, 2);
    CHECK(r->owner == NULL);
    job_record_free(r);
    CHECK_EQ(state_of(b, z), JOB_STATE_CANCELED);
    r = get_rec(b, y);
    CHECK_EQ(r->state, JOB_STATE_RUNNING);
    CHECK_EQ(r->attempt, 1);
    CHECK_STR_EQ(r->owner, job_store_owner(b));
    job_record_free(r);
    CHECK_EQ(job_store_finish(a1, x, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_CONFLICT);
    CHECK_OK(job_store_finish(b, y, JOB_STATE_SUCCEEDED, NULL, &err), &err);
    job_store_close(a2);
    job_store_close(b);
    job_store_close(a1);
}

/* A drain (requeue_running) gives back this owner's jobs only, without counting an
 * attempt. */
static void test_lease_requeue_running_own(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", 60000, 3);
    job_store *b = open_node(loc, "b", 60000, 3);
    char p[JOB_ID_SIZE], q[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 90, p);
    submit(a, 10, q);
    claim(a, got);
    CHECK_STR_EQ(got, p);
    claim(b, got);
    CHECK_STR_EQ(got, q);
    bo_error err;
    bo_error_clear(&err);
    size_t n = 9;
    CHECK_OK(job_store_requeue_running(a, &n, &err), &err);
    CHECK_EQ(n, 1);
    job_record *r = get_rec(a, p);
    CHECK_EQ(r->state, JOB_STATE_QUEUED);
    CHECK_EQ(r->attempt, 1);
    CHECK(r->owner == NULL);
    job_record_free(r);
    r = get_rec(a, q);
    CHECK_EQ(r->state, JOB_STATE_RUNNING);
    CHECK_STR_EQ(r->owner, job_store_owner(b));
    job_record_free(r);
    CHECK_OK(job_store_requeue_running(b, &n, &err), &err);
    CHECK_EQ(n, 1);
    CHECK_EQ(state_of(a, q), JOB_STATE_QUEUED);
    CHECK_OK(job_store_requeue_running(a, &n, &err), &err);
    CHECK_EQ(n, 0);
    job_store_close(b);
    job_store_close(a);
}

/* Expiry counts attempts: with max_attempts 2, the second lease to run out fails the job
 * with reason "crash"; a cancel_requested job whose lease runs out is canceled. */
static void test_lease_attempts_exhausted(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", LEASE_MS, 2);
    job_store *b = open_node(loc, "b", LEASE_MS, 2);
    char j[JOB_ID_SIZE], k[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 50, j);
    claim(a, got);
    wait_past_lease();
    bo_error err;
    bo_error_clear(&err);
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 1);
    CHECK_EQ(n_fail, 0);
    claim(b, got);
    CHECK_STR_EQ(got, j);
    wait_past_lease();
    CHECK_OK(job_store_requeue_expired(a, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 0);
    CHECK_EQ(n_fail, 1);
    CHECK_EQ(n_canc, 0);
    job_record *r = get_rec(a, j);
    CHECK_EQ(r->state, JOB_STATE_FAILED);
    CHECK_STR_EQ(r->reason, "crash");
    CHECK_EQ(r->attempt, 2);
    CHECK_EQ(r->lease_until, 0);
    job_record_free(r);
    CHECK_EQ(job_store_finish(b, j, JOB_STATE_SUCCEEDED, NULL, NULL), BO_ERR_CONFLICT);

    submit(a, 50, k);
    claim(a, got);
    CHECK_STR_EQ(got, k);
    job_state now;
    CHECK_OK(job_store_cancel(b, k, &now, &err), &err);
    CHECK_EQ(now, JOB_STATE_CANCEL_REQUESTED);
    wait_past_lease();
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 0);
    CHECK_EQ(n_fail, 0);
    CHECK_EQ(n_canc, 1);
    CHECK_EQ(state_of(a, k), JOB_STATE_CANCELED);
    job_store_close(b);
    job_store_close(a);
}

/* renew_leases keeps every job of its owner from running out (and only its owner's): a
 * job of node b, which does not renew, is requeued meanwhile. */
static void test_lease_renew(void) {
    const char *loc = fresh_db();
    job_store *a = open_node(loc, "a", LEASE_MS, 3);
    job_store *b = open_node(loc, "b", LEASE_MS, 3);
    char j1[JOB_ID_SIZE], j2[JOB_ID_SIZE], j3[JOB_ID_SIZE], got[JOB_ID_SIZE];
    submit(a, 90, j1);
    submit(a, 80, j2);
    submit(a, 10, j3);
    claim(a, got);
    claim(a, got);
    claim(b, got);
    CHECK_STR_EQ(got, j3);
    bo_error err;
    bo_error_clear(&err);
    size_t requeued = 0;
    for (int i = 0; i < 3 * LEASE_MS / 100; ++i) { /* three leases long */
        sleep_ms(100);
        size_t n = 9, n_req = 9, n_fail = 9, n_canc = 9;
        CHECK_OK(job_store_renew_leases(a, &n, &err), &err);
        CHECK_EQ(n, 2);
        CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
        CHECK_EQ(n_fail + n_canc, 0);
        requeued += n_req;
    }
    CHECK_EQ(requeued, 1); /* j3 */
    CHECK_EQ(state_of(a, j1), JOB_STATE_RUNNING);
    CHECK_EQ(state_of(a, j2), JOB_STATE_RUNNING);
    CHECK_EQ(state_of(a, j3), JOB_STATE_QUEUED);
    wait_past_lease();
    size_t n_req = 9, n_fail = 9, n_canc = 9;
    CHECK_OK(job_store_requeue_expired(b, &n_req, &n_fail, &n_canc, &err), &err);
    CHECK_EQ(n_req, 2);
    job_store_close(b);
    job_store_close(a);
}

/* The node lock (job_store_lock_node) of a connection, taken before start-up recovery so
 * that a second daemon started under a live one's node name cannot requeue its jobs. On
 * SQLite it is the file "<database>.node-NAME.lock" (removed here so that the temp folder
 * goes). */
static void remove_lock_files(const char *loc, const char *const *nodes, size_t n) {
    for (size_t i = 0; !store_on_pg() && i < n; ++i) {
        char path[400];
        (void)snprintf(path, sizeof path, "%s.node-%s.lock", loc, nodes[i]);
        CHECK_EQ(unlink(path), 0);
    }
}

/* job_store_lock_node until it stops answering BO_ERR_CONFLICT or about 5 s pass (a
 * PostgreSQL server ends a closed connection's session, and frees its locks, a moment
 * after the close). */
static bo_status lock_node_within(job_store *s, bo_error *err) {
    bo_status st = BO_ERR_CONFLICT;
    for (int i = 0; i < 100 && st == BO_ERR_CONFLICT; ++i) {
        bo_error_clear(err);
        st = job_store_lock_node(s, err);
        if (st == BO_ERR_CONFLICT) {
            sleep_ms(50);
        }
    }
    return st;
}

/* A node's lock is held by one connection: another connection of the same node, in this
 * process too, is refused with BO_ERR_CONFLICT naming the node; another node is not; the
 * holder may ask again; closing the holder frees it for the next. */
static void test_node_lock(void) {
    const char *loc = fresh_db();
    job_store *a1 = open_node(loc, "a", LEASE_MS, 3);
    job_store *a2 = open_node(loc, "a", LEASE_MS, 3);
    job_store *b = open_node(loc, "b", LEASE_MS, 3);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job_store_lock_node(a1, &err), &err);
    CHECK_OK(job_store_lock_node(a1, &err), &err); /* the holder again */
    bo_error_clear(&err);
    CHECK_EQ(job_store_lock_node(a2, &err), BO_ERR_CONFLICT);
    CHECK_CONTAINS(err.message, "another bvhoptd runs as node a on this queue");
    CHECK_CONTAINS(err.message, "--node");
    bo_error_clear(&err);
    CHECK_OK(job_store_lock_node(b, &err), &err);
    /* Refused, a2 still works as a connection (a tool may read through it). */
    char id[JOB_ID_SIZE];
    submit(a2, 50, id);
    CHECK_EQ(state_of(a1, id), JOB_STATE_QUEUED);

    job_store_close(a1);
    CHECK_OK(lock_node_within(a2, &err), &err);
    job_store *a3 = open_node(loc, "a", LEASE_MS, 3);
    bo_error_clear(&err);
    CHECK_EQ(job_store_lock_node(a3, &err), BO_ERR_CONFLICT); /* a2 holds it now */
    job_store_close(a3);
    job_store_close(b);
    job_store_close(a2);
    static const char *const nodes[] = {"a", "b"};
    remove_lock_files(loc, nodes, 2);
}

/* A process that dies holding its node's lock (kill -9: nothing closed) does not keep
 * it: the next daemon of the node starts. */
static void test_node_lock_dies_with_process(void) {
    const char *loc = fresh_db();
    job_store_close(open_node(loc, "a", LEASE_MS, 3)); /* the schema, before the child */
    int ready[2];
    CHECK_EQ(pipe(ready), 0);
    pid_t child = fork();
    CHECK(child >= 0);
    if (child == 0) {
        job_store_options opts;
        job_store_options_defaults(&opts);
        (void)snprintf(opts.node, sizeof opts.node, "a");
        job_store *s = NULL;
        char ok =
            job_store_open(loc, &opts, &s, NULL) == BO_OK && job_store_lock_node(s, NULL) == BO_OK
                ? 'y'
                : 'n';
        if (write(ready[1], &ok, 1) != 1) {
            _exit(2);
        }
        for (;;) {
            pause(); /* until killed, holding the lock */
        }
    }
    (void)close(ready[1]);
    char ok = 0;
    CHECK_EQ(read(ready[0], &ok, 1), 1);
    (void)close(ready[0]);
    CHECK_EQ(ok, 'y');
    job_store *a = open_node(loc, "a", LEASE_MS, 3);
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job_store_lock_node(a, &err), BO_ERR_CONFLICT); /* the child holds it */
    CHECK_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    CHECK_EQ(waitpid(child, &status, 0), child);
    CHECK_OK(lock_node_within(a, &err), &err);
    job_store_close(a);
    static const char *const nodes[] = {"a"};
    remove_lock_files(loc, nodes, 1);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_recover_attempts),
        BO_TEST(test_lease_conflicts),
        BO_TEST(test_lease_same_owner_claims_again),
        BO_TEST(test_lease_recover_restarted_node),
        BO_TEST(test_lease_requeue_running_own),
        BO_TEST(test_lease_attempts_exhausted),
        BO_TEST(test_lease_renew),
        BO_TEST(test_node_lock),
        BO_TEST(test_node_lock_dies_with_process),
    };
    return store_test_main(argc, argv, cases, sizeof cases / sizeof cases[0], NULL, 0, NULL, 0);
}
