/* svc_auth: bearer tokens from a file, checked in constant time. */
#ifndef SERVICE_SVC_AUTH_H
#define SERVICE_SVC_AUTH_H

#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>

typedef struct svc_tokens svc_tokens;

/* The longest token accepted, in bytes (a file line or a list entry). */
#define SVC_TOKEN_MAX_LEN 512

/* Loads tokens, one per line (surrounding blanks trimmed; empty lines and lines starting
 * with '#' skipped). A file without any token is BO_ERR_INVALID_ARG: an empty list would
 * lock everyone out, or worse be read as "no auth". */
bo_status svc_tokens_load(const char *path, svc_tokens **out /* out */, bo_error *err);

/* Builds a token set from n strings (for tests). */
bo_status svc_tokens_from_list(const char *const *tokens, size_t n, svc_tokens **out /* out */,
                               bo_error *err);

void svc_tokens_destroy(svc_tokens *tokens);

/* True when the Authorization header value is "Bearer <t>" for a known t. Every stored
 * token is compared, each in time that depends only on its own length. */
bool svc_tokens_check(const svc_tokens *tokens, const char *authorization);

/* Constant-time equality of a (na bytes) with the secret b (nb bytes): the time depends
 * on nb only. */
bool svc_ct_equal(const char *a, size_t na, const char *b, size_t nb);

#endif
