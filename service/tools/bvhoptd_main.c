/* bvhoptd: parse the command line, start the server, print the listening line, wait
 * for SIGTERM or SIGINT, drain, exit. Signals are taken with sigwait in this thread
 * (blocked everywhere else before any thread starts), so no handler runs async code. */
#include "service/svc_config.h"
#include "service/svc_server.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int fail(const char *what, const bo_error *err, int code) {
    (void)fprintf(stderr, "bvhoptd: %s: %s\n", what, err->message);
    return code;
}

int main(int argc, char **argv) {
    svc_config cfg;
    svc_config_defaults(&cfg);
    bo_error err;
    bo_error_clear(&err);
    bool help = false;
    if (svc_config_parse_args(&cfg, argc, argv, &help, &err) != BO_OK) {
        (void)fprintf(stderr, "%s", svc_config_usage());
        return fail("bad command line", &err, 2);
    }
    if (help) {
        (void)fputs(svc_config_usage(), stdout);
        return 0;
    }
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    pthread_sigmask(SIG_BLOCK, &set, NULL);
    /* A client closing its socket mid-response must not kill the daemon. */
    (void)signal(SIGPIPE, SIG_IGN);

    svc_server *srv = NULL;
    bo_status st = svc_server_create(&cfg, &srv, &err);
    if (st != BO_OK) {
        return fail("start-up failed", &err, st == BO_ERR_INVALID_ARG ? 2 : 1);
    }
    (void)printf("{\"event\":\"listening\",\"address\":\"%s\",\"port\":%u}\n", cfg.host,
                 (unsigned)svc_server_port(srv));
    (void)fflush(stdout);

    int sig = 0;
    while (sigwait(&set, &sig) != 0) {
    }
    (void)fprintf(stderr, "{\"event\":\"signal\",\"signal\":%d}\n", sig);
    bo_error_clear(&err);
    st = svc_server_drain(srv, &err);
    bool abandoned = svc_server_workers_running(srv);
    svc_server_destroy(srv);
    if (st != BO_OK) {
        return fail("drain failed", &err, 1);
    }
    if (abandoned) {
        /* A worker is still rendering a job that is already requeued: leave now, without
         * running exit handlers under its feet. */
        (void)fflush(stdout);
        (void)fflush(stderr);
        _exit(0);
    }
    return 0;
}
