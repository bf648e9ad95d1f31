/* The PostgreSQL back end when the build found no libpq: the location is refused with a
 * message that says how to get it. */
#include "store_backend.h"

bo_status job__pg_open(job_store *store, const char *location, bo_error *err) {
    (void)store;
    (void)location;
    return bo_error_set(err, BO_ERR_INVALID_ARG,
                        "job store: this bvhopt was built without libpq (install libpq-dev "
                        "and rebuild) and cannot open a postgresql:// store");
}
