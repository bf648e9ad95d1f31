/* svc_orphans: what a crashed run leaves in its job folder (DATA/jobs/ID/), cleared
 * before the job runs again. A POV-Ray child gets SIGKILL when the daemon dies
 * (job__povray_render); its pid file, DATA/jobs/ID/povray.pid ("PID PGID START"), lets the
 * next start-up kill one that survived even so. Temp files are the *.tmp of atomic
 * writes and the *.tmp.* of images written under a temporary name and of POV-Ray's
 * scratch files. With a queue shared by several daemons, the caller's filter keeps the
 * folders of jobs another daemon runs out of the sweep. */
#ifndef SERVICE_SVC_ORPHANS_H
#define SERVICE_SVC_ORPHANS_H

#include "core/status.h"
#include "svc_files.h"

#include <stdbool.h>
#include <stddef.h>

/* At start-up, before any worker runs: for each jobs_root/ * /povray.pid, SIGKILL to
 * process group PGID when process PID still runs, is POV-Ray in group PGID and started
 * at START (svc_orphans_is_povray), waiting (up to 2 s) until it is dead; then the pid
 * file is removed either way, and the folder's temp files too. Each kill and each pid
 * file not acted on is logged, with a summary line when there was anything to do.
 * Folders filter (may be NULL) says are in use by another daemon are skipped.
 * BO_ERR_IO when jobs_root cannot be read. */
bo_status svc_orphans_sweep(const char *jobs_root, const svc_job_filter *filter, bo_error *err);

/* Removes the temp files (*.tmp, *.tmp.*: regular files only) directly in job_dir.
 * *n_removed may be NULL. A missing folder is not an error. */
bo_status svc_orphans_clean_job_dir(const char *job_dir, size_t *n_removed, bo_error *err);

/* Whether process pid runs (a zombie does not), names POV-Ray ("povray" in its comm, or
 * in the file name of its argv[0]), is in process group pgid and, unless start is 0,
 * started at `start` (field 22 of /proc/PID/stat: a reused pid started later). Reads
 * /proc. */
bool svc_orphans_is_povray(long pid, long pgid, unsigned long long start);

#endif
