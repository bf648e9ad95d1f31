/* The one-shot SIGINT flag of the long bvhopt commands (cli_interrupt.h). */
#include "cli_interrupt.h"

#include <signal.h>
#include <string.h>

/* Process-wide state, and unavoidably so: a signal handler can reach nothing else, and
 * the disposition it replaces belongs to the process. The flag is written only by the
 * handler and by install; `previous` and `installed` only by install and restore, from
 * the one command that runs at a time (not nested, cli_interrupt.h). */
static volatile sig_atomic_t interrupted_flag;
static struct sigaction previous; /* what install replaced, put back by restore */
static bool installed;            /* previous holds a disposition to put back */

static void on_sigint(int sig) {
    (void)sig;
    interrupted_flag = 1;
}

void job__cli_interrupt_install(void) {
    interrupted_flag = 0;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_sigint;
    (void)sigemptyset(&sa.sa_mask);
    /* SA_RESETHAND: the handler runs once, then SIGINT is fatal again, so a second
     * Ctrl-C ends a run that does not stop fast enough. No SA_RESTART: a blocking read
     * (none today) should see EINTR rather than wait on. */
    sa.sa_flags = SA_RESETHAND;
    installed = sigaction(SIGINT, &sa, &previous) == 0;
}

void job__cli_interrupt_restore(void) {
    if (installed) {
        (void)sigaction(SIGINT, &previous, NULL);
        installed = false;
    }
}

bool job__cli_interrupted(void) {
    return interrupted_flag != 0;
}

bool job__cli_interrupt_cancel(void *user) {
    (void)user;
    return interrupted_flag != 0;
}
