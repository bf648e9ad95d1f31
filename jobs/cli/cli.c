/* The bvhopt command table and dispatch, help and version, and the option-parsing and
 * diagnostic helpers the subcommands share. */
#include "cli_help.h"
#include "cli_internal.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

static int cli_help(int argc, char **argv, const job_cli_io *io);
static int cli_version(int argc, char **argv, const job_cli_io *io);

/* Every subcommand, in help order. A new one is a row here and a run function. */
static const job__cli_command commands[] = {
    {"check", "SCENE.pov [-L DIR]... [--confine] [--json]",
     "parse a POV-Ray scene and summarise it, or print its first error", job__cli_check},
    {"build",
     "FILE [--builder median|sweep|binned] [--bins N] [--collapse [--max-leaf N]] [--ct X] "
     "[--ci Y] [--repeat N] [-o TREE.bvh] [--json] [-L DIR]... [--confine]",
     "read a mesh or .pov scene, build a BVH and report its SAH cost", job__cli_build},
    {"optimize",
     "FILE [--builder median|sweep|binned] [--bins N] [--select combined|area|random] "
     "[--batch F] [--time-limit S] [--max-batches N] [--target-cost C] [--converge N] "
     "[--random-after N] [--seed N] [--collapse [--max-leaf N]] [--ct X] [--ci Y] "
     "[--trace FILE.csv|FILE.json] [--parallel] [--threads N] [--start TREE.bvh] [-o TREE.bvh] "
     "[--json] [-L DIR]... [--confine]",
     "build a BVH, improve it with the insertion optimizer, report the SAH cost",
     job__cli_optimize},
    {"main", "[--scene FILE] [--out DIR] [--reference povray|none] [-L DIR]... [--confine]",
     "the main job: bundled scene, sweep SAH, optimize (max 10 s), collapse (max 8)",
     job__cli_main},
    {"convert", "MESH -o SCENE.pov [--normals] [--width W] [--height H] [-L DIR]... [--confine]",
     "write a mesh as a POV-Ray scene (mesh2, camera framing it, one light)", job__cli_convert},
    {"generate", "KIND -o SCENE.pov [--seed N] [--size N]",
     "write a stiff test scene (room, far, far6, slivers, coplanar, ...; see below)",
     job__cli_generate},
    {"render",
     "SCENE.pov -o OUT.exr [--width W] [--height H] [--threads N] "
     "[--intersect watertight|povray] [--inspect X,Y] [build and optimize options] "
     "[--bvh TREE.bvh] "
     "[--reference povray|REF.exr] [--report FILE.json] [-L DIR]... [--confine]",
     "ray-trace a scene as POV-Ray does (EXR + PNG preview), optionally against a reference "
     "(every differing pixel explained)",
     job__cli_render},
    {"batch",
     "DIR [--baseline FILE] [--write-baseline FILE] [--out DIR] [--json FILE] [--markdown FILE] "
     "[--junit FILE] [--threshold-* X] [job settings: --width W --height H --builder B "
     "--time-limit S --max-batches N --target-cost C --seed N --reference povray ...] [-L DIR]... "
     "[--confine] [--slurm [--slurm-partition P] [--slurm-time MIN] [--sbatch PATH]]",
     "run every DIR/*.pov as a job (or a Slurm array task) and judge the batch (pass/warn/fail)",
     job__cli_batch},
    {"help", "[COMMAND]", "show this help, or a command's full help", cli_help},
    {"version", "", "show the version", cli_version},
};

#define N_COMMANDS (sizeof commands / sizeof commands[0])

/* `bvhopt help` / `--help`: the commands, their synopses and the notes all share.
 * `bvhopt help COMMAND`: that command's full help, as `bvhopt COMMAND --help`. */
static int cli_help(int argc, char **argv, const job_cli_io *io) {
    if (argc >= 2) {
        for (size_t c = 0; c < N_COMMANDS; ++c) {
            if (strcmp(argv[1], commands[c].name) == 0) {
                job__cli_print_usage(io, argv[1]);
                return JOB_CLI_EXIT_OK;
            }
        }
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             "help: unknown command '%s' (try 'bvhopt "
                             "--help')",
                             argv[1]);
    }
    job__cli_print(io, "usage: bvhopt COMMAND [ARGS]\n\ncommands:\n");
    for (size_t c = 0; c < N_COMMANDS; ++c) {
        job__cli_print(io, "  %-9s %s\n", commands[c].name, commands[c].summary);
    }
    job__cli_print(io, "\n");
    for (size_t c = 0; c < N_COMMANDS; ++c) {
        job__cli_print(io, "  bvhopt %s%s%s\n", commands[c].name, *commands[c].synopsis ? " " : "",
                       commands[c].synopsis);
    }
    job__cli_print(io, "\nEvery command's options, explained: 'bvhopt COMMAND --help' (or "
                       "'bvhopt help COMMAND').\n");
    job__cli_print(io, "%s", job__cli_help_footer);
    return JOB_CLI_EXIT_OK;
}

static int cli_version(int argc, char **argv, const job_cli_io *io) {
    (void)argc;
    (void)argv;
    job__cli_print(io, "bvhopt %s\n", BO_VERSION);
    return JOB_CLI_EXIT_OK;
}

void job__cli_print_usage(const job_cli_io *io, const char *name) {
    for (size_t c = 0; c < N_COMMANDS; ++c) {
        if (strcmp(commands[c].name, name) != 0) {
            continue;
        }
        job__cli_print(io, "usage: bvhopt %s%s%s\n  %s\n", name, *commands[c].synopsis ? " " : "",
                       commands[c].synopsis, commands[c].summary);
        const char *const *text = job__cli_help_text(name);
        if (text != NULL) {
            job__cli_print(io, "\n");
            for (size_t k = 0; text[k] != NULL; ++k) {
                job__cli_print(io, "%s", text[k]);
            }
            job__cli_print(io, "%s", job__cli_help_footer);
        }
    }
}

int job_cli_run(int argc, char **argv, const job_cli_io *io) {
    job_cli_io std_io = {stdout, stderr};
    if (!io) {
        io = &std_io;
    }
    if (argc < 2) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "no command given (try 'bvhopt --help')");
    }
    const char *name = argv[1];
    if (strcmp(name, "--help") == 0 || strcmp(name, "-h") == 0) {
        name = "help";
    } else if (strcmp(name, "--version") == 0) {
        name = "version";
    }
    for (size_t c = 0; c < N_COMMANDS; ++c) {
        if (strcmp(name, commands[c].name) == 0) {
            int rc = commands[c].run(argc - 1, argv + 1, io);
            errno = 0;
            if ((fflush(io->out) != 0 || ferror(io->out)) && rc == JOB_CLI_EXIT_OK) {
                return job__cli_fail(io, JOB_CLI_EXIT_INPUT, "cannot write the output: %s",
                                     errno ? strerror(errno) : "write error");
            }
            return rc;
        }
    }
    return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "unknown command '%s' (try 'bvhopt --help')",
                         name);
}

void job__cli_print(const job_cli_io *io, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    (void)vfprintf(io->out, fmt, ap);
    va_end(ap);
}

int job__cli_fail(const job_cli_io *io, int exit_code, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    for (char *p = msg; *p; ++p) {
        if (iscntrl((unsigned char)*p)) {
            *p = ' ';
        }
    }
    /* Nothing useful is left to do when stderr itself fails. */
    (void)fprintf(io->err, "bvhopt: %s\n", msg);
    (void)fflush(io->err);
    return exit_code;
}

int job__cli_fail_error(const job_cli_io *io, const bo_error *err) {
    int code = err->status == BO_ERR_INTERNAL || (unsigned)err->status >= BO_STATUS_COUNT
                   ? JOB_CLI_EXIT_INTERNAL
                   : JOB_CLI_EXIT_INPUT;
    if (code == JOB_CLI_EXIT_INTERNAL) {
        return job__cli_fail(io, code, "internal error: %s", err->message);
    }
    return job__cli_fail(io, code, "%s",
                         err->message[0] ? err->message : bo_status_text(err->status));
}

int job__cli_library_option(const char *cmd, int argc, char **argv, int *i, const job_cli_io *io,
                            job__library_paths *lib) {
    const char *arg = argv[*i];
    if (strcmp(arg, "--confine") == 0) {
        if (lib->n > 0) {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                 "%s: --confine searches only the scene's folder; drop the -L "
                                 "folders",
                                 cmd);
        }
        lib->confined = true;
        return 0;
    }
    if (strncmp(arg, "-L", 2) != 0) {
        return -1;
    }
    if (lib->confined) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             "%s: --confine searches only the scene's folder; drop the -L "
                             "folders",
                             cmd);
    }
    const char *dir = arg + 2; /* -LDIR */
    if (*dir == '\0') {
        if (*i + 1 >= argc) {
            return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: -L needs a folder", cmd);
        }
        *i += 1;
        dir = argv[*i];
    }
    if (*dir == '\0') {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: -L needs a folder, got ''", cmd);
    }
    if (lib->n >= JOB_MAX_LIBRARY_PATHS) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, "%s: at most %d -L folders, got more", cmd,
                             JOB_MAX_LIBRARY_PATHS);
    }
    lib->dirs[lib->n++] = dir;
    return 0;
}

bool job__cli_option(int argc, char **argv, int *i, const char *name, const char **value) {
    const char *arg = argv[*i];
    size_t n = strlen(name);
    if (strncmp(arg, name, n) != 0) {
        return false;
    }
    if (arg[n] == '=') {
        *value = arg + n + 1;
        return true;
    }
    if (arg[n] != '\0') {
        return false; /* a longer option with this prefix */
    }
    if (*i + 1 < argc) {
        *i += 1;
        *value = argv[*i];
    } else {
        *value = NULL;
    }
    return true;
}

bool job__cli_parse_u64(const char *s, uint64_t lo, uint64_t hi, uint64_t *out) {
    if (!s || !isdigit((unsigned char)s[0])) {
        return false; /* strtoull would take "-1" and " 1" */
    }
    errno = 0;
    char *end = NULL;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno != 0 || *end != '\0' || v < lo || v > hi) {
        return false;
    }
    *out = (uint64_t)v;
    return true;
}

bool job__cli_parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out) {
    uint64_t v = 0;
    if (!job__cli_parse_u64(s, lo, hi, &v)) {
        return false;
    }
    *out = (uint32_t)v;
    return true;
}

/* strtod over the whole string, finite; leading blanks are refused. */
static bool parse_finite(const char *s, double *out) {
    if (!s || !*s || isspace((unsigned char)s[0])) {
        return false;
    }
    errno = 0;
    char *end = NULL;
    double v = strtod(s, &end);
    if (errno != 0 || *end != '\0' || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

bool job__cli_parse_non_negative(const char *s, double *out) {
    double v = 0.0;
    if (!parse_finite(s, &v) || !(v >= 0.0)) {
        return false;
    }
    *out = v == 0.0 ? 0.0 : v; /* "-0" is 0 */
    return true;
}

bool job__cli_parse_positive(const char *s, double *out) {
    double v = 0.0;
    if (!parse_finite(s, &v) || !(v > 0.0)) {
        return false;
    }
    *out = v;
    return true;
}
