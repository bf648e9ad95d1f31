/* Shared pieces of the bvhopt subcommands: the command table entry, one-line
 * diagnostics and option parsing. Private to the jobs module. */
#ifndef JOBS_CLI_INTERNAL_H
#define JOBS_CLI_INTERNAL_H

#include "build_run.h"
#include "core/render.h"
#include "core/status.h"
#include "jobs/cli.h"
#include "optimize_run.h"

#include <jansson.h>
#include <stdbool.h>
#include <stdint.h>

/* One subcommand. run gets argv[0] = the command name, and returns a JOB_CLI_EXIT_*. */
typedef struct job__cli_command {
    const char *name;
    const char *synopsis; /* arguments after the name, for help */
    const char *summary;  /* one line, for help */
    int (*run)(int argc, char **argv, const job_cli_io *io);
} job__cli_command;

int job__cli_build(int argc, char **argv, const job_cli_io *io);
int job__cli_optimize(int argc, char **argv, const job_cli_io *io);
int job__cli_main(int argc, char **argv, const job_cli_io *io);
int job__cli_check(int argc, char **argv, const job_cli_io *io);
int job__cli_convert(int argc, char **argv, const job_cli_io *io);
int job__cli_generate(int argc, char **argv, const job_cli_io *io);
int job__cli_render(int argc, char **argv, const job_cli_io *io);
int job__cli_batch(int argc, char **argv, const job_cli_io *io);

/* Parses argv[*i] when it is one of `bvhopt optimize`'s optimizer options (--select,
 * --batch, --time-limit, --max-batches, --target-cost, --converge, --random-after, --seed,
 * --trace) into cfg / *trace_path. Returns -1 when it is none of them, 0 when it was
 * parsed, else the exit status of the usage error it printed ("optimize: ..."). */
int job__cli_optimizer_option(int argc, char **argv, int *i, const job_cli_io *io,
                              bvh_optimize_config *cfg, const char **trace_path);

/* The tree options `build` and `optimize` share. Which were given, for the checks. */
typedef struct job__cli_build_flags {
    bool bins_set;
    bool max_leaf_set;
} job__cli_build_flags;

/* Parses argv[*i] when it is --builder, --bins, --max-leaf, --ct, --ci, --collapse or -L
 * into spec. Returns -1 when it is none of them, 0 when it was parsed, else the exit status
 * of the usage error it printed ("CMD: ..."). */
int job__cli_build_option(const char *cmd, int argc, char **argv, int *i, const job_cli_io *io,
                          job__build_spec *spec, job__cli_build_flags *flags);

/* After parsing: FILE given, --bins only with binned, --max-leaf only with --collapse,
 * -L only with a .pov FILE; sets the default collapse cap. Returns -1 when fine, else the exit
 * status. */
int job__cli_build_options_check(const char *cmd, const job_cli_io *io, job__build_spec *spec,
                                 const job__cli_build_flags *flags);

/* Parses argv[*i] when it is "-L DIR" or "-LDIR" (a folder searched for the #include
 * files of a .pov scene: appended to lib) or "--confine" (includes only from the scene's
 * own folder, as the service reads scenes: sets lib->confined). Returns -1 when argv[*i]
 * is something else, 0 when it was parsed, else the exit status of the usage error it
 * printed ("CMD: ..."): no DIR, an empty one, more than JOB_MAX_LIBRARY_PATHS, -L with
 * --confine. */
int job__cli_library_option(const char *cmd, int argc, char **argv, int *i, const job_cli_io *io,
                            job__library_paths *lib);

/* A word that is no known option: an unknown "-x" is a usage error, else it is FILE,
 * stored in *path unless one was given already. Returns -1 when fine, else the exit
 * status. */
int job__cli_file_argument(const char *cmd, const job_cli_io *io, const char *arg,
                           const char **path);

/* The text report of a finished build pipeline (scene, counts, builder, leaf policy,
 * tree shape, SAH cost with its constants, timings). */
void job__cli_print_report(const job_cli_io *io, const job__build_spec *spec,
                           const job__build_result *res);

/* The optimizer's lines of a text report: SAH cost before -> after in the spec's leaf
 * policy with the reduction and the cost constants, then the stop reason, batches,
 * optimizer time and moves. */
/* `render --inspect`: the record of one pixel's ray, a few lines of text. */
void job__cli_print_probe(const job_cli_io *io, const render_pixel_probe *p);

void job__cli_print_optimize_summary(const job_cli_io *io, const job__build_spec *spec,
                                     const job__optimize_run *run);

/* Prints `report` (taking ownership; NULL means it could not be built) as the one JSON
 * object of --json, and returns the exit status. */
int job__cli_print_json(const job_cli_io *io, json_t *report);

/* Prints "usage: bvhopt NAME SYNOPSIS" for the command `name`, from the command table. */
void job__cli_print_usage(const job_cli_io *io, const char *name);

/* printf to io->out. Write errors are not checked per call: job_cli_run checks the
 * stream once, after the command, and turns a failed write into an error. */
void job__cli_print(const job_cli_io *io, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Writes "bvhopt: <message>\n" to io->err, with any control character in the message
 * (a newline from a library's text) replaced by a space, and returns exit_code. */
int job__cli_fail(const job_cli_io *io, int exit_code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* job__cli_fail with err's message and the exit status for err's status:
 * BO_ERR_INTERNAL (and unknown codes) -> JOB_CLI_EXIT_INTERNAL, the rest -> INPUT. */
int job__cli_fail_error(const job_cli_io *io, const bo_error *err);

/* Matches argv[*i] against the option `name` (e.g. "--bins") written as "--bins VALUE"
 * or "--bins=VALUE". Returns false when argv[*i] is something else. On a match, *value
 * is the value (NULL when it is missing) and *i points at the last word used. */
bool job__cli_option(int argc, char **argv, int *i, const char *name, const char **value);

/* Parses a whole decimal integer in [lo, hi]. */
bool job__cli_parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out);

/* Parses a whole decimal integer in [lo, hi], 64-bit. */
bool job__cli_parse_u64(const char *s, uint64_t lo, uint64_t hi, uint64_t *out);

/* Parses a whole finite number >= 0. */
bool job__cli_parse_non_negative(const char *s, double *out);

/* Parses a whole finite number > 0. */
bool job__cli_parse_positive(const char *s, double *out);

#endif
