/* bvhopt: the command-line front end. Everything it does lives in bvhopt_jobs (cli.c). */
#include "jobs/cli.h"

int main(int argc, char **argv) {
    return job_cli_run(argc, argv, NULL);
}
