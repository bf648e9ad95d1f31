/* The status table and the first-error-wins bo_error helpers. */
#include "core/status.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *const status_names[] = {
#define BO_STATUS_NAME(name, text) #name,
    BO_STATUS_MAP(BO_STATUS_NAME)
#undef BO_STATUS_NAME
};

static const char *const status_texts[] = {
#define BO_STATUS_TEXT(name, text) text,
    BO_STATUS_MAP(BO_STATUS_TEXT)
#undef BO_STATUS_TEXT
};

const char *bo_status_name(bo_status status) {
    if ((unsigned)status >= BO_STATUS_COUNT) {
        return "UNKNOWN";
    }
    return status_names[status];
}

const char *bo_status_text(bo_status status) {
    if ((unsigned)status >= BO_STATUS_COUNT) {
        return "unknown status";
    }
    return status_texts[status];
}

void bo_error_clear(bo_error *err) {
    if (err) {
        memset(err, 0, sizeof *err);
        err->status = BO_OK;
    }
}

/* fmt is the caller's printf format (checked at bo_error_set's call sites). */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 0)))
#endif
static void error_format(bo_error *err, bo_status status, const char *fmt, va_list ap) {
    err->status = status;
    vsnprintf(err->message, sizeof err->message, fmt, ap);
}

bo_status bo_error_set(bo_error *err, bo_status status, const char *fmt, ...) {
    if (err && err->status == BO_OK && status != BO_OK) {
        va_list ap;
        va_start(ap, fmt);
        error_format(err, status, fmt, ap);
        va_end(ap);
    }
    return status;
}

bo_status bo_error_set_at(bo_error *err, bo_status status, const char *file, uint32_t line,
                          uint32_t column, const char *fmt, ...) {
    if (err && err->status == BO_OK && status != BO_OK) {
        va_list ap;
        va_start(ap, fmt);
        error_format(err, status, fmt, ap);
        va_end(ap);
        snprintf(err->file, sizeof err->file, "%s", file ? file : "");
        err->line = line;
        err->column = column;
    }
    return status;
}

void bo_error_prefix(bo_error *err, const char *fmt, ...) {
    if (!err || err->status == BO_OK) {
        return;
    }
    char prefix[BO_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(prefix, sizeof prefix, fmt, ap);
    va_end(ap);
    /* Truncation is fine here: the message keeps its prefix and as much as fits. */
    size_t lp = strlen(prefix);
    size_t lm = strlen(err->message);
    if (lp >= sizeof err->message) {
        lp = sizeof err->message - 1;
    }
    if (lp + lm >= sizeof err->message) {
        lm = sizeof err->message - 1 - lp;
    }
    memmove(err->message + lp, err->message, lm);
    memcpy(err->message, prefix, lp);
    err->message[lp + lm] = '\0';
}
