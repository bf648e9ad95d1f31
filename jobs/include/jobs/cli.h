/* The bvhopt command line, as a library call so that tests and other programs can run it.
 *
 *   bvhopt build FILE [--builder median|sweep|binned] [--bins N] [--collapse
 *                     [--max-leaf N]] [--ct X] [--ci Y] [--repeat N] [--json]
 *   bvhopt optimize FILE [--builder ...] [--select combined|area|random] [--batch F]
 *                        [--time-limit S] [--max-batches N] [--target-cost C]
 *                        [--converge N] [--random-after N] [--seed N]
 *                        [--collapse [--max-leaf N]] [--ct X] [--ci Y]
 *                        [--trace FILE.csv|FILE.json] [--json]
 *   bvhopt main [--scene FILE]
 *   bvhopt help | --help | -h,  bvhopt --version
 *
 * Subcommands come from one table in cli.c; each parses its own options. Results go to
 * io->out. A failure writes exactly one line, "bvhopt: <message>", to io->err and nothing
 * to io->out for --json. */
#ifndef JOBS_CLI_H
#define JOBS_CLI_H

#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Exit statuses of job_cli_run. */
enum {
    JOB_CLI_EXIT_OK = 0,
    JOB_CLI_EXIT_INPUT = 1,    /* bad input data: missing/unreadable/invalid scene file */
    JOB_CLI_EXIT_USAGE = 2,    /* bad command line */
    JOB_CLI_EXIT_INTERNAL = 3, /* a bug: e.g. a built tree failed bvh_validate */
};

typedef struct job_cli_io {
    FILE *out; /* results */
    FILE *err; /* the one-line diagnostics */
} job_cli_io;

/* Runs the command line argv[0..argc) (argv[0] is the program name and is ignored).
 * io NULL means stdout and stderr. Returns one of the JOB_CLI_EXIT_* statuses. */
int job_cli_run(int argc, char **argv, const job_cli_io *io);

#ifdef __cplusplus
}
#endif

#endif
