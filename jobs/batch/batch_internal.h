/* Pieces the batch files share (batch_eval.c, batch_json.c, batch_report.c). Private to
 * the jobs module. */
#ifndef JOBS_BATCH_INTERNAL_H
#define JOBS_BATCH_INTERNAL_H

#include <stdbool.h>
#include <stddef.h>

/* True when s is valid UTF-8 without control characters (U+0000-U+001F, U+007F). */
bool job__batch_text_is_clean(const char *s);

/* Copies src into dst (size >= 1), each byte of an invalid UTF-8 sequence and each control
 * character replaced by '?', cut at a character boundary to fit. */
void job__batch_copy_clean(char *dst, size_t size, const char *src);

#endif
