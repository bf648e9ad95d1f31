/* The job store (jobs/job_store.h) with several connections at once, each a thread with
 * its own store, on either back end: concurrent claims take every job exactly once, a
 * lister paging through the jobs others are submitting sees each once and in order, and
 * several stores opening a new database at once create its schema once. Without options
 * on a temp SQLite file; with --store-url-file FILE on the PostgreSQL database that FILE
 * names (store_test_db.h). */
#include "check.h"
#include "jobs/job_store.h"
#include "store_test_db.h"
#include "store_test_util.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define N_CONCURRENT 200
#define MAX_CLAIMERS 4

static pthread_barrier_t start_line;
static pthread_barrier_t first_claims;

typedef struct claimer {
    const char *path;
    char ids[N_CONCURRENT][JOB_ID_SIZE];
    int n;
    int errors;
} claimer;

static void *claim_loop(void *arg) {
    claimer *c = arg;
    job_store *s = NULL;
    if (job_store_open(c->path, NULL, &s, NULL) != BO_OK) {
        c->errors++;
    }
    (void)pthread_barrier_wait(&start_line); /* every connection open, then race */
    if (!s) {
        (void)pthread_barrier_wait(&first_claims); /* the others must not wait forever */
        return NULL;
    }
    for (bool first = true; s; first = false) {
        job_record *r = NULL;
        bo_status st = job_store_claim(s, &r, NULL);
        if (first) {
            /* SQLite's busy handler backs off in growing sleeps, so a connection that lost
               the first race can sleep through every later claim; meeting again after one
               claim each makes every connection take part, and the rest stays a race. */
            (void)pthread_barrier_wait(&first_claims);
        }
        if (st == BO_ERR_NOT_FOUND) {
            break;
        }
        if (st != BO_OK || c->n >= N_CONCURRENT) {
            c->errors++;
            job_record_free(r);
            break;
        }
        memcpy(c->ids[c->n++], r->id, JOB_ID_SIZE);
        job_record_free(r);
        /* A worker works between claims; this gives the other connections their turns. */
        (void)nanosleep(&(struct timespec){0, 300 * 1000}, NULL);
    }
    job_store_close(s);
    return NULL;
}

static int cmp_id(const void *a, const void *b) {
    return strcmp(a, b);
}

/* Several connections (threads, each with its own store) claim 200 queued jobs at once:
 * every job is claimed exactly once, and every connection takes part. SQLite has one writer
 * at a time, so two connections are its real case; PostgreSQL claims concurrently
 * (SKIP LOCKED), so more of them race there. */
static void test_concurrent_claim(void) {
    const char *path = fresh_db();
    const int n_claimers = store_on_pg() ? MAX_CLAIMERS : 2;
    job_store *s = open_store(path);
    static char submitted[N_CONCURRENT][JOB_ID_SIZE];
    for (int i = 0; i < N_CONCURRENT; ++i) {
        submit(s, (i * 37) % 101, submitted[i]);
    }
    static claimer c[MAX_CLAIMERS];
    pthread_t th[MAX_CLAIMERS];
    CHECK_EQ(pthread_barrier_init(&start_line, NULL, (unsigned)n_claimers), 0);
    CHECK_EQ(pthread_barrier_init(&first_claims, NULL, (unsigned)n_claimers), 0);
    for (int t = 0; t < n_claimers; ++t) {
        memset(&c[t], 0, sizeof c[t]);
        c[t].path = path;
        CHECK_EQ(pthread_create(&th[t], NULL, claim_loop, &c[t]), 0);
    }
    int total = 0;
    for (int t = 0; t < n_claimers; ++t) {
        CHECK_EQ(pthread_join(th[t], NULL), 0);
        CHECK_EQ(c[t].errors, 0);
        CHECK_GT(c[t].n, 0); /* every connection really claimed */
        total += c[t].n;
    }
    CHECK_EQ(pthread_barrier_destroy(&start_line), 0);
    CHECK_EQ(pthread_barrier_destroy(&first_claims), 0);
    CHECK_EQ(total, N_CONCURRENT);
    static char all[MAX_CLAIMERS * N_CONCURRENT][JOB_ID_SIZE];
    int n = 0;
    for (int t = 0; t < n_claimers; ++t) {
        for (int i = 0; i < c[t].n; ++i) {
            memcpy(all[n++], c[t].ids[i], JOB_ID_SIZE);
        }
    }
    /* Sorted only to compare two sets: the claim order has its own test. */
    qsort(all, (size_t)n, JOB_ID_SIZE, cmp_id);
    qsort(submitted, N_CONCURRENT, JOB_ID_SIZE, cmp_id);
    for (int i = 0; i < n && i < N_CONCURRENT; ++i) {
        CHECK_STR_EQ(all[i], submitted[i]); /* each job claimed exactly once */
    }
    for (int i = 0; i < N_CONCURRENT; ++i) {
        CHECK_EQ(state_of(s, submitted[i]), JOB_STATE_RUNNING);
    }
    job_store_close(s);
}

/* Jobs submitted by several connections at once while another pages through the list
 * with the cursor: the lister sees every job exactly once, in seq order, and the numbers
 * have no gaps. A sequence drawn before commit would let a later page pass a number that
 * an earlier transaction fills in afterwards, and that job would never be listed. */
#define N_SUBMITTERS  4
#define N_PER_SUBMIT  50
#define N_LIST_SUBMIT (N_SUBMITTERS * N_PER_SUBMIT)

typedef struct submitter {
    const char *loc;
    int errors;
} submitter;

static void *submit_loop(void *arg) {
    submitter *sub = arg;
    job_store *s = NULL;
    if (job_store_open(sub->loc, NULL, &s, NULL) != BO_OK) {
        sub->errors++;
    }
    (void)pthread_barrier_wait(&start_line);
    for (int i = 0; s && i < N_PER_SUBMIT; ++i) {
        char id[JOB_ID_SIZE];
        sub->errors += job_store_submit(s, SPEC, 50, NULL, NULL, 0, id, NULL, NULL) != BO_OK;
    }
    job_store_close(s);
    return NULL;
}

static void test_list_while_submitting(void) {
    const char *loc = fresh_db();
    job_store *s = open_store(loc);
    static submitter subs[N_SUBMITTERS];
    pthread_t th[N_SUBMITTERS];
    CHECK_EQ(pthread_barrier_init(&start_line, NULL, N_SUBMITTERS + 1), 0);
    for (int t = 0; t < N_SUBMITTERS; ++t) {
        subs[t] = (submitter){.loc = loc};
        CHECK_EQ(pthread_create(&th[t], NULL, submit_loop, &subs[t]), 0);
    }
    (void)pthread_barrier_wait(&start_line);
    static char seen[N_LIST_SUBMIT][JOB_ID_SIZE];
    int n_seen = 0, errors = 0;
    int64_t last = 0;
    int64_t deadline = 0;
    for (int round = 0; n_seen < N_LIST_SUBMIT && errors == 0; ++round) {
        char cursor[JOB_CURSOR_SIZE], next[JOB_CURSOR_SIZE];
        (void)snprintf(cursor, sizeof cursor, "%lld", (long long)last);
        job_record *recs = NULL;
        size_t n = 0;
        bo_error err;
        bo_error_clear(&err);
        if (job_store_list(s, NULL, 7, cursor, &recs, &n, next, &err) != BO_OK) {
            fprintf(stderr, "list: %s\n", err.message);
            errors++;
        }
        for (size_t i = 0; i < n; ++i) {
            CHECK_EQ(recs[i].seq, last + 1); /* in order, and no number passed over */
            last = recs[i].seq;
            if (n_seen < N_LIST_SUBMIT) {
                memcpy(seen[n_seen++], recs[i].id, JOB_ID_SIZE);
            }
        }
        job_record_array_free(recs, n);
        struct timespec now;
        (void)clock_gettime(CLOCK_MONOTONIC, &now);
        int64_t now_ms = (int64_t)now.tv_sec * 1000 + now.tv_nsec / 1000000;
        deadline = round == 0 ? now_ms + 30000 : deadline;
        if (now_ms > deadline) {
            fprintf(stderr, "listing saw %d of %d jobs in 30 s\n", n_seen, N_LIST_SUBMIT);
            errors++;
        }
    }
    for (int t = 0; t < N_SUBMITTERS; ++t) {
        CHECK_EQ(pthread_join(th[t], NULL), 0);
        CHECK_EQ(subs[t].errors, 0);
    }
    CHECK_EQ(pthread_barrier_destroy(&start_line), 0);
    CHECK_EQ(errors, 0);
    CHECK_EQ(n_seen, N_LIST_SUBMIT);
    CHECK_EQ(count_jobs(s, NULL), N_LIST_SUBMIT);
    /* Sorted only to find duplicates; the order was checked above (seq + 1 each). */
    qsort(seen, (size_t)n_seen, JOB_ID_SIZE, cmp_id);
    for (int i = 1; i < n_seen; ++i) {
        CHECK(strcmp(seen[i - 1], seen[i]) != 0);
    }
    job_store_close(s);
}

/* Several daemons opening a new database at once: each open succeeds and the schema is
 * created once (PostgreSQL: under the schema lock; SQLite: BEGIN IMMEDIATE). */
#define N_OPENERS 6

typedef struct opener {
    const char *loc;
    bo_status st;
    char message[BO_ERROR_MESSAGE_MAX];
} opener;

static void *open_and_submit(void *arg) {
    opener *o = arg;
    (void)pthread_barrier_wait(&start_line);
    job_store *s = NULL;
    bo_error err;
    bo_error_clear(&err);
    o->st = job_store_open(o->loc, NULL, &s, &err);
    if (o->st == BO_OK) {
        char id[JOB_ID_SIZE];
        o->st = job_store_submit(s, SPEC, 50, NULL, NULL, 0, id, NULL, &err);
    }
    (void)snprintf(o->message, sizeof o->message, "%s", err.message);
    job_store_close(s);
    return NULL;
}

static void test_concurrent_open(void) {
    const char *loc = fresh_db();
    static opener o[N_OPENERS];
    pthread_t th[N_OPENERS];
    CHECK_EQ(pthread_barrier_init(&start_line, NULL, N_OPENERS), 0);
    for (int t = 0; t < N_OPENERS; ++t) {
        o[t] = (opener){.loc = loc};
        CHECK_EQ(pthread_create(&th[t], NULL, open_and_submit, &o[t]), 0);
    }
    for (int t = 0; t < N_OPENERS; ++t) {
        CHECK_EQ(pthread_join(th[t], NULL), 0);
        if (o[t].st != BO_OK) {
            fprintf(stderr, "opener %d: %s\n", t, o[t].message);
        }
        CHECK_EQ(o[t].st, BO_OK);
    }
    CHECK_EQ(pthread_barrier_destroy(&start_line), 0);
    job_store *s = open_store(loc);
    CHECK_EQ(count_jobs(s, NULL), N_OPENERS);
    job_store_close(s);
    if (store_on_pg()) {
        CHECK_EQ(db_count("SELECT count(*) FROM bvhopt_schema"), 1);
    }
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_concurrent_claim),
        BO_TEST(test_list_while_submitting),
        BO_TEST(test_concurrent_open),
    };
    return store_test_main(argc, argv, cases, sizeof cases / sizeof cases[0], NULL, 0, NULL, 0);
}
