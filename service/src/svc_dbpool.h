/* svc_dbpool: job_store connections for the HTTP threads. A job_store is one SQLite
 * connection for one thread at a time; handlers borrow one for a short transaction. */
#ifndef SERVICE_SVC_DBPOOL_H
#define SERVICE_SVC_DBPOOL_H

#include "jobs/job_store.h"

typedef struct svc_dbpool svc_dbpool;

/* Opens n connections to path. */
bo_status svc_dbpool_create(const char *path, const job_store_options *opts, size_t n,
                            svc_dbpool **out /* out */, bo_error *err);
void svc_dbpool_destroy(svc_dbpool *pool);

/* Borrows a connection, waiting while all are borrowed. */
job_store *svc_dbpool_acquire(svc_dbpool *pool);
void svc_dbpool_release(svc_dbpool *pool, job_store *store);

#endif
