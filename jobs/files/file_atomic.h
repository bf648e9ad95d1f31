/* Safe file writes (Redis-style): write PATH.tmp, fflush, fsync, close, rename it over
 * PATH, fsync the folder. A reader sees the old file or the whole new one, never a
 * torn one. Private to the jobs module. */
#ifndef JOBS_FILE_ATOMIC_H
#define JOBS_FILE_ATOMIC_H

#include "core/status.h"

#include <stdio.h>

typedef struct job__file_atomic job__file_atomic;

/* Creates (truncates) PATH.tmp for writing. On failure *out is NULL and err names the
 * temp path, the operation and errno's text (BO_ERR_IO, or BO_ERR_NOMEM). */
bo_status job__file_atomic_open(const char *path, job__file_atomic **out /* out */, bo_error *err);

/* The stream to write to (borrowed; valid until commit or abort). */
FILE *job__file_atomic_stream(job__file_atomic *f);

/* Checks the stream for write errors, then fflush, fsync, fclose, rename to PATH and
 * fsync of PATH's folder, every return checked. Always frees f; on failure the temp
 * file is removed, PATH is left as it was, and err says which step failed. */
bo_status job__file_atomic_commit(job__file_atomic *f, bo_error *err);

/* Closes and removes the temp file and frees f. NULL-safe. */
void job__file_atomic_abort(job__file_atomic *f);

/* For files another library wrote (OpenImageIO writes its images itself): fsync tmp,
 * rename it to path, fsync path's folder. On failure tmp is removed. */
bo_status job__file_atomic_publish(const char *tmp, const char *path, bo_error *err);

#endif
