/* Printing a subcommand's JSON report: the one object --json puts on stdout. */
#include "cli_internal.h"

#include <stdlib.h>

int job__cli_print_json(const job_cli_io *io, json_t *report) {
    if (!report) {
        return job__cli_fail(io, JOB_CLI_EXIT_INTERNAL, "cannot build the JSON report");
    }
    char *text = json_dumps(report, JSON_INDENT(2));
    json_decref(report);
    if (!text) {
        return job__cli_fail(io, JOB_CLI_EXIT_INTERNAL, "cannot encode the JSON report");
    }
    job__cli_print(io, "%s\n", text);
    free(text);
    return JOB_CLI_EXIT_OK;
}
