/* Ctrl-C for the long bvhopt commands (optimize, render, batch): the first SIGINT only
 * sets a flag, which the commands' progress and cancel callbacks poll, so that the run
 * stops at its next check and the command still reports (optimize: the best tree so far,
 * stop reason "interrupted") and exits with JOB__CLI_EXIT_INTERRUPTED. The handler is
 * one-shot (SA_RESETHAND): a second Ctrl-C kills the process at once, as usual. Core
 * knows nothing of signals; this is the only place that touches them. Private to the
 * jobs module. */
#ifndef JOBS_CLI_INTERRUPT_H
#define JOBS_CLI_INTERRUPT_H

#include <stdbool.h>

/* What a shell reports for a process killed by SIGINT (128 + 2), so that scripts that
 * test for an interrupted child see the same either way. */
#define JOB__CLI_EXIT_INTERRUPTED 130

/* Installs the one-shot SIGINT handler and clears the flag. Pair with
 * job__cli_interrupt_restore. Not nested: one command at a time. */
void job__cli_interrupt_install(void);

/* Puts back the SIGINT disposition that install replaced (also after the handler fired
 * and reset itself). */
void job__cli_interrupt_restore(void);

/* True once SIGINT arrived after install. Async-signal-safe to set, cheap to poll. */
bool job__cli_interrupted(void);

/* Callback shapes for the hooks that poll it: bvh_progress_fn-like "go on?" and
 * render/pipeline "cancel?" (user unused). */
bool job__cli_interrupt_cancel(void *user);

#endif
