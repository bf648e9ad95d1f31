/* Private to the scene store (scene_store.c, scene_store_tar.c, scene_store_tree.c). */
#ifndef JOBS_SCENE_STORE_INTERNAL_H
#define JOBS_SCENE_STORE_INTERNAL_H

#include "core/status.h"
#include "jobs/scene_store.h"

#include <stdbool.h>
#include <stdint.h>

/* Copy and hash buffers. */
#define SCENE_STORE_CHUNK 65536

/* Longest entry name accepted in a tar (bytes). Keeps ROOT/.tmp-x/<name> well under
 * PATH_MAX, where libarchive would otherwise chdir(2) (process-wide) for deep paths. */
#define SCENE_STORE_NAME_MAX 1024

/* "a/b", malloc'd; NULL when out of memory. */
char *scene_store__join(const char *a, const char *b);

/* BO_ERR_IO "cannot <op> '<path>': strerror(e)" with e saved (unless err already holds
 * an error). Returns BO_ERR_IO, or BO_ERR_NOMEM when e is ENOMEM. */
bo_status scene_store__io_error(bo_error *err, const char *op, const char *path, int e);

/* Removes path and, without following symbolic links, everything under it. A missing
 * path is not an error. */
bo_status scene_store__remove_tree(const char *path, bo_error *err);

/* Counts the regular files under dir and their bytes; with do_fsync, also fsyncs every
 * file and every folder (dir included). Anything that is neither a regular file nor a
 * folder is BO_ERR_INTERNAL: the store never writes one. */
bo_status scene_store__walk(const char *dir, bool do_fsync, uint32_t *files /* out */,
                            uint64_t *bytes /* out */, bo_error *err);

/* Applies the main-file rule of scene_store.h to the scene folder dir: the only .pov at
 * the top level, else scene.pov, else main.pov. When the top level holds no .pov and
 * nothing but one folder (a tar made with `tar czf room.tar.gz room/`), that folder is
 * the top level. BO_ERR_INVALID_ARG lists what was found. */
bo_status scene_store__find_main(const char *dir, char main_file[256] /* out */, bo_error *err);

/* Extracts the tar (or tar.gz) read from fd, at its start, into the existing empty folder
 * dest (an absolute path without symbolic links). Every entry is checked first (names,
 * types, limits). The bytes read are hashed and must give expect_id, else
 * BO_ERR_CONFLICT (the upload changed while it was stored). */
bo_status scene_store__extract_tar(int fd, const char *dest, const scene_store_limits *lim,
                                   const char *expect_id, bo_error *err);

#endif
