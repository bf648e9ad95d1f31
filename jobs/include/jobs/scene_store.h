/* scene_store: uploaded scenes, content-addressed. A scene is stored under
 * ROOT/<id>/ where id is the SHA-256 of the uploaded bytes (the raw .pov, or the tar as
 * sent), so the same upload twice is the same scene (the second put says `existed`).
 *
 * Kinds of upload:
 *   - a raw .pov text: stored as ROOT/<id>/scene.pov;
 *   - a tar, optionally gzip-compressed (detected from the bytes, not trusted from the
 *     content type): extracted with libarchive's secure flags into ROOT/<id>/. Refused
 *     with BO_ERR_INVALID_ARG: absolute paths, any ".." component, symbolic or hard
 *     links, device/fifo entries, names with control characters; BO_ERR_LIMIT: more than
 *     max_entries entries or more than max_unpacked_bytes in all. The main file is the
 *     only .pov at the top level, else "scene.pov" or "main.pov" at the top level; none
 *     or several without either: BO_ERR_INVALID_ARG listing what was found.
 * Extraction goes to ROOT/.tmp-<random>/ and is renamed into place only when whole, so a
 * crash leaves no half scene under an id (scene_store_open removes stale .tmp-*). */
#ifndef JOBS_SCENE_STORE_H
#define JOBS_SCENE_STORE_H

#include "core/status.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SCENE_ID_LEN  64
#define SCENE_ID_SIZE (SCENE_ID_LEN + 1)

typedef enum scene_upload_kind {
    SCENE_UPLOAD_POV, /* text/x-povray */
    SCENE_UPLOAD_TAR, /* application/x-tar or application/gzip (gzip detected) */
} scene_upload_kind;

typedef struct scene_store_limits {
    uint64_t max_unpacked_bytes; /* 256 MiB */
    uint32_t max_entries;        /* 1000 */
} scene_store_limits;

void scene_store_limits_defaults(scene_store_limits *lim);

typedef struct scene_store_info {
    char id[SCENE_ID_SIZE];
    uint32_t files;     /* regular files stored */
    uint64_t bytes;     /* their total size */
    bool existed;       /* the id was already stored; nothing was written */
    char main_file[256]; /* relative to the scene folder: "scene.pov", "room/room.pov" */
} scene_store_info;

/* Creates ROOT if needed and removes leftover ROOT/.tmp-* folders. */
bo_status scene_store_open(const char *root, bo_error *err);

/* Stores the upload held in the file upload_path (the daemon streams bodies to a temp
 * file; that file is left in place). lim NULL means defaults. A put of a stored scene
 * sets its folder's modification time to now: retention counts a scene's age from its
 * last upload. */
bo_status scene_store_put(const char *root, const char *upload_path, scene_upload_kind kind,
                          const scene_store_limits *lim, scene_store_info *out /* out */,
                          bo_error *err);

/* Path of the main .pov of a stored scene (ROOT/<id>/<main_file>) into buf.
 * BO_ERR_INVALID_ARG for a malformed id, BO_ERR_NOT_FOUND when not stored. */
bo_status scene_store_main_path(const char *root, const char *id, char *buf, size_t size,
                                bo_error *err);

/* Removes stored scene id: its folder is first renamed to a ROOT/.tmp-* name (so a crash
 * never leaves half a scene under its id; scene_store_open removes the rest), then
 * deleted. BO_ERR_NOT_FOUND when not stored, BO_ERR_INVALID_ARG for a malformed id. */
bo_status scene_store_remove(const char *root, const char *id, bo_error *err);

#ifdef __cplusplus
}
#endif

#endif
