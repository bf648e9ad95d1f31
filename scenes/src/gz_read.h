/* Whole-file reads for the importers: a probe for plain files and an in-memory gunzip.
 * Private to the scenes module. */
#ifndef SCENES_GZ_READ_H
#define SCENES_GZ_READ_H

#include "core/status.h"

#include <stddef.h>
#include <stdint.h>

/* Opens `path` for reading, checks that bytes can be read from it (a directory cannot)
 * and stores its size in *size. Fails with BO_ERR_IO and strerror's text, naming the
 * path. */
bo_status scene__file_probe(const char *path, uint64_t *size /* out */, bo_error *err);

/* Reads the gzip file at `path` and decompresses it into a new malloc'ed buffer: *data
 * (free() it; one spare NUL byte follows the content) holding *n_bytes bytes.
 * Concatenated gzip members are decoded in sequence, and anything after a member that
 * is not another gzip header is ignored, as gunzip and zlib's gzread do.
 * Fails, naming the path, with BO_ERR_IO (open/read), BO_ERR_LIMIT (the file or the
 * decompressed data exceeds max_bytes), BO_ERR_PARSE (not gzip, corrupt or truncated)
 * or BO_ERR_NOMEM. On failure *data is NULL and *n_bytes 0. */
bo_status scene__gz_read_file(const char *path, uint64_t max_bytes, unsigned char **data /* out */,
                              size_t *n_bytes /* out */, bo_error *err);

#endif
