/* SHA-256 (FIPS 180-4), for content addresses of uploaded scenes, artifact checksums and
 * idempotency body hashes. Incremental, so files are hashed as they stream. */
#ifndef JOBS_SHA256_H
#define JOBS_SHA256_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct job_sha256 {
    uint32_t h[8];
    uint64_t n_bytes;
    uint8_t block[64];
    size_t n_block;
} job_sha256;

void job_sha256_init(job_sha256 *s);
void job_sha256_update(job_sha256 *s, const void *data, size_t n);
/* Writes 64 lowercase hex characters and a NUL. */
void job_sha256_final_hex(job_sha256 *s, char hex[65]);
/* One call: hash of n bytes. */
void job_sha256_hex(const void *data, size_t n, char hex[65]);

#ifdef __cplusplus
}
#endif

#endif
