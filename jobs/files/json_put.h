/* The one helper every JSON writer of the jobs module shares. Private to the module. */
#ifndef JOBS_JSON_PUT_H
#define JOBS_JSON_PUT_H

#include <jansson.h>
#include <stdbool.h>

/* Sets obj[key] = value, taking value's reference; false when value is NULL (an
 * allocation failed while making it) or the set failed, so that a writer can chain
 * `ok = ok && job__json_put(...)` and check once. */
static inline bool job__json_put(json_t *obj, const char *key, json_t *value) {
    return json_object_set_new(obj, key, value) == 0;
}

#endif
