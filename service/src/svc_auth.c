/* Bearer tokens. The comparison never exits early, so response time does not tell how
 * many leading characters of a guess were right. */
#include "svc_auth.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define MAX_TOKENS 256

struct svc_tokens {
    size_t n;
    char *tok[MAX_TOKENS];
    size_t len[MAX_TOKENS];
};

void svc_tokens_destroy(svc_tokens *tokens) {
    if (tokens == NULL) {
        return;
    }
    for (size_t i = 0; i < tokens->n; i++) {
        free(tokens->tok[i]);
    }
    free(tokens);
}

static bo_status add_token(svc_tokens *t, const char *s, size_t n, bo_error *err) {
    if (t->n == MAX_TOKENS) {
        return bo_error_set(err, BO_ERR_LIMIT, "more than %d tokens", MAX_TOKENS);
    }
    if (n > SVC_TOKEN_MAX_LEN) {
        return bo_error_set(err, BO_ERR_LIMIT, "a token longer than %d bytes", SVC_TOKEN_MAX_LEN);
    }
    char *copy = malloc(n + 1);
    if (copy == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for a token");
    }
    memcpy(copy, s, n);
    copy[n] = '\0';
    t->tok[t->n] = copy;
    t->len[t->n] = n;
    t->n++;
    return BO_OK;
}

bo_status svc_tokens_from_list(const char *const *tokens, size_t n, svc_tokens **out,
                               bo_error *err) {
    *out = NULL;
    svc_tokens *t = calloc(1, sizeof *t);
    if (t == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for tokens");
    }
    for (size_t i = 0; i < n; i++) {
        bo_status st = add_token(t, tokens[i], strlen(tokens[i]), err);
        if (st != BO_OK) {
            svc_tokens_destroy(t);
            return st;
        }
    }
    *out = t;
    return BO_OK;
}

/* Trims blanks at both ends of line[0..*n). */
static const char *trim(const char *line, size_t *n) {
    while (*n > 0 && (line[*n - 1] == '\n' || line[*n - 1] == '\r' || line[*n - 1] == ' ' ||
                      line[*n - 1] == '\t')) {
        (*n)--;
    }
    while (*n > 0 && (line[0] == ' ' || line[0] == '\t')) {
        line++;
        (*n)--;
    }
    return line;
}

bo_status svc_tokens_load(const char *path, svc_tokens **out, bo_error *err) {
    *out = NULL;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        int e = errno;
        bo_error_set(err, BO_ERR_IO, "%s: cannot open the tokens file: %s", path, strerror(e));
        return BO_ERR_IO;
    }
    svc_tokens *t = calloc(1, sizeof *t);
    if (t == NULL) {
        (void)fclose(f);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for tokens");
    }
    bo_status st = BO_OK;
    char line[SVC_TOKEN_MAX_LEN + 2];
    unsigned lineno = 0;
    while (st == BO_OK && fgets(line, sizeof line, f) != NULL) {
        lineno++;
        size_t n = strlen(line);
        if (n == sizeof line - 1 && line[n - 1] != '\n') {
            st = bo_error_set(err, BO_ERR_INVALID_ARG, "%s:%u: token longer than %d bytes", path,
                              lineno, SVC_TOKEN_MAX_LEN);
            break;
        }
        const char *tok = trim(line, &n);
        if (n > 0 && tok[0] != '#') {
            st = add_token(t, tok, n, err);
        }
    }
    if (st == BO_OK && ferror(f)) {
        st = bo_error_set(err, BO_ERR_IO, "%s: read error", path);
    }
    if (fclose(f) != 0 && st == BO_OK) {
        st = bo_error_set(err, BO_ERR_IO, "%s: close failed", path);
    }
    if (st == BO_OK && t->n == 0) {
        st = bo_error_set(err, BO_ERR_INVALID_ARG, "%s: no token in the file", path);
    }
    if (st != BO_OK) {
        svc_tokens_destroy(t);
        return st;
    }
    *out = t;
    return BO_OK;
}

bool svc_ct_equal(const char *a, size_t na, const char *b, size_t nb) {
    /* volatile keeps the compiler from turning the loop into an early-exit memcmp. */
    volatile unsigned char diff = (unsigned char)(na != nb);
    for (size_t i = 0; i < nb; i++) {
        unsigned char x = i < na ? (unsigned char)a[i] : 0;
        diff |= (unsigned char)(x ^ (unsigned char)b[i]);
    }
    return diff == 0;
}

bool svc_tokens_check(const svc_tokens *tokens, const char *authorization) {
    if (tokens == NULL || authorization == NULL || strncasecmp(authorization, "Bearer ", 7) != 0) {
        return false;
    }
    const char *given = authorization + 7;
    while (*given == ' ') {
        given++;
    }
    size_t n = strlen(given);
    while (n > 0 && given[n - 1] == ' ') {
        n--;
    }
    bool ok = false;
    for (size_t i = 0; i < tokens->n; i++) {
        /* No break: every token is compared whatever matched before. */
        ok |= svc_ct_equal(given, n, tokens->tok[i], tokens->len[i]);
    }
    return ok && n > 0;
}
