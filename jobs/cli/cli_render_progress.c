/* `bvhopt render`'s progress line and its Ctrl-C checks (cli_render_internal.h): the
 * phases, the renders with their time left, and the renderer's cancel hook. */
#include "cli_interrupt.h"
#include "cli_render_internal.h"

#define CMD "render"

/* What is left of the renders, once one has finished (their mean time); else -1. */
static double renders_left(const render_progress *rp) {
    if (rp->renders_done == 0 || rp->renders_done >= rp->renders_total) {
        return -1.0;
    }
    double mean = rp->render_seconds / rp->renders_done;
    double left = mean * (rp->renders_total - rp->renders_done) -
                  (job__build_now_seconds() - rp->render_start);
    return left > 0.0 ? left : 0.0;
}

void job__cli_render_progress_draw(render_progress *rp) {
    char elapsed[32], left[32];
    bool rendering = rp->renders_total > 0 && rp->renders_done < rp->renders_total;
    double remaining = rendering ? renders_left(rp) : -1.0;
    if (rendering) {
        job__cli_progress_draw(
            &rp->line, CMD ": rendering %u of %u, %s elapsed, %s left%s", rp->renders_done + 1,
            rp->renders_total,
            job__cli_progress_time(job__cli_progress_elapsed(&rp->line), elapsed, sizeof elapsed),
            job__cli_progress_time(remaining, left, sizeof left),
            job__cli_interrupted() ? "; interrupted, stopping" : "");
    } else {
        job__cli_progress_draw(
            &rp->line, CMD ": %s, %s elapsed, ? left", rp->phase,
            job__cli_progress_time(job__cli_progress_elapsed(&rp->line), elapsed, sizeof elapsed));
    }
}

bo_status job__cli_render_enter_phase(render_progress *rp, const char *phase, bo_error *err) {
    rp->phase = phase;
    job__cli_render_progress_draw(rp);
    if (job__cli_interrupted()) {
        return bo_error_set(err, BO_ERR_CANCELLED, "interrupted before %s", phase);
    }
    return BO_OK;
}

bool job__cli_render_cancel(void *user) {
    render_progress *rp = user;
    if (job__cli_progress_due(&rp->line)) {
        job__cli_render_progress_draw(rp);
    }
    return job__cli_interrupted();
}
