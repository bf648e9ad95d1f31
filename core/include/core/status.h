/* bo_status and bo_error: the one status vocabulary of every bvhopt module.
 *
 * Contract: a fallible function returns bo_status and takes `bo_error *err` last
 * (NULL allowed). The first error set on an err sticks (bo_error_set does nothing
 * once err->status != BO_OK), so outer layers can only add context with
 * bo_error_prefix. */
#ifndef CORE_STATUS_H
#define CORE_STATUS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* X(name, short text). The order fixes the numeric values. */
#define BO_STATUS_MAP(X)                                                                        \
    X(OK, "ok")                                                                                 \
    X(INVALID_ARG, "invalid argument")                                                          \
    X(NOMEM, "out of memory")                                                                   \
    X(IO, "input/output error")                                                                 \
    X(PARSE, "parse error")                                                                     \
    X(LIMIT, "limit exceeded")                                                                  \
    X(NOT_FOUND, "not found")                                                                   \
    X(CONFLICT, "conflict")                                                                     \
    X(CANCELLED, "cancelled")                                                                   \
    X(EXTERNAL, "external program failed")                                                      \
    X(INTERNAL, "internal error")

typedef enum bo_status {
#define BO_STATUS_ENUM(name, text) BO_ERR_##name,
    BO_STATUS_MAP(BO_STATUS_ENUM)
#undef BO_STATUS_ENUM
        BO_STATUS_COUNT
} bo_status;

#define BO_OK BO_ERR_OK

#define BO_ERROR_MESSAGE_MAX 512
#define BO_ERROR_FILE_MAX    256

typedef struct bo_error {
    bo_status status;
    int saved_errno;               /* errno at the failure, 0 if none */
    char file[BO_ERROR_FILE_MAX];  /* source location of a parse error, "" if none */
    uint32_t line, column;         /* 1-based; 0 = unknown */
    uint64_t offset;               /* byte offset in the file */
    char message[BO_ERROR_MESSAGE_MAX];
} bo_error;

/* "INVALID_ARG", ... */
const char *bo_status_name(bo_status status);
/* "invalid argument", ... */
const char *bo_status_text(bo_status status);

/* Resets err to BO_OK with empty fields. NULL-safe. */
void bo_error_clear(bo_error *err);

/* Sets status and a printf-style message unless err already holds an error.
 * Returns status so callers can write `return bo_error_set(err, ...)`. NULL-safe. */
bo_status bo_error_set(bo_error *err, bo_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Like bo_error_set, and also records a source location. */
bo_status bo_error_set_at(bo_error *err, bo_status status, const char *file, uint32_t line,
                          uint32_t column, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 6, 7)))
#endif
    ;

/* Prepends "context" to the message of an error already set ("job 42: ..."). */
void bo_error_prefix(bo_error *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

#ifdef __cplusplus
}
#endif

#endif
