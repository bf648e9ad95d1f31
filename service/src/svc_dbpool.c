/* A fixed set of store connections behind a mutex and a condition variable. */
#include "svc_dbpool.h"

#include <pthread.h>
#include <stdlib.h>

struct svc_dbpool {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    job_store **free_list;
    size_t n_free, n;
    job_store **all;
};

void svc_dbpool_destroy(svc_dbpool *pool) {
    if (pool == NULL) {
        return;
    }
    for (size_t i = 0; i < pool->n; i++) {
        job_store_close(pool->all[i]);
    }
    pthread_cond_destroy(&pool->cv);
    pthread_mutex_destroy(&pool->mu);
    free(pool->free_list);
    free(pool->all);
    free(pool);
}

bo_status svc_dbpool_create(const char *path, const job_store_options *opts, size_t n,
                            svc_dbpool **out, bo_error *err) {
    *out = NULL;
    svc_dbpool *pool = calloc(1, sizeof *pool);
    if (pool == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the store pool");
    }
    /* Arrays of connection pointers. */
    pool->all = calloc(n, sizeof(job_store *));       /* NOLINT(bugprone-sizeof-expression) */
    pool->free_list = calloc(n, sizeof(job_store *)); /* NOLINT(bugprone-sizeof-expression) */
    if (pool->all == NULL || pool->free_list == NULL) {
        free(pool->all);
        free(pool->free_list);
        free(pool);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the store pool");
    }
    pthread_mutex_init(&pool->mu, NULL);
    pthread_cond_init(&pool->cv, NULL);
    for (size_t i = 0; i < n; i++) {
        bo_status st = job_store_open(path, opts, &pool->all[i], err);
        if (st != BO_OK) {
            svc_dbpool_destroy(pool);
            return st;
        }
        pool->n++;
        pool->free_list[pool->n_free++] = pool->all[i];
    }
    *out = pool;
    return BO_OK;
}

job_store *svc_dbpool_acquire(svc_dbpool *pool) {
    pthread_mutex_lock(&pool->mu);
    while (pool->n_free == 0) {
        pthread_cond_wait(&pool->cv, &pool->mu);
    }
    job_store *s = pool->free_list[--pool->n_free];
    pthread_mutex_unlock(&pool->mu);
    return s;
}

void svc_dbpool_release(svc_dbpool *pool, job_store *store) {
    pthread_mutex_lock(&pool->mu);
    pool->free_list[pool->n_free++] = store;
    pthread_cond_signal(&pool->cv);
    pthread_mutex_unlock(&pool->mu);
}
