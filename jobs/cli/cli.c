/* The bvhopt command table and dispatch, help and version, and the option-parsing and
 * diagnostic helpers the subcommands share. */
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
     "[--ci Y] [--repeat N] [--json] [-L DIR]... [--confine]",
     "read a mesh or .pov scene, build a BVH and report its SAH cost", job__cli_build},
    {"optimize",
     "FILE [--builder median|sweep|binned] [--bins N] [--select combined|area|random] "
     "[--batch F] [--time-limit S] [--max-batches N] [--target-cost C] [--converge N] "
     "[--random-after N] [--seed N] [--collapse [--max-leaf N]] [--ct X] [--ci Y] "
     "[--trace FILE.csv|FILE.json] [--parallel] [--threads N] [--json] [-L DIR]... [--confine]",
     "build a BVH, improve it with the insertion optimizer, report the SAH cost",
     job__cli_optimize},
    {"main", "[--scene FILE] [-L DIR]... [--confine]",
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
    {"help", "", "show this help", cli_help},
    {"version", "", "show the version", cli_version},
};

#define N_COMMANDS (sizeof commands / sizeof commands[0])

/* In parts: C11 compilers need only take string literals of up to 4095 characters. */
static const char *const help_details[] = {
    "\n"
    "check options:\n"
    "  -L DIR           also search DIR for #include files (after the scene's folder;\n"
    "                   repeatable, in order). build, optimize, main and convert take it too\n"
    "  --confine        read includes only from the scene's own folder, as bvhoptd does:\n"
    "                   an absolute name, '..' or a symlink out is an error at the\n"
    "                   #include (for scripts that run scenes they did not write; no -L).\n"
    "                   Every command that takes -L takes it\n"
    "  --json           print one JSON object: counts, the resolved camera, warnings\n"
    "  A scene error is one line on stderr, \"bvhopt: file:line:column: message\", exit 1.\n"
    "\n"
    "build options:\n"
    "  --builder NAME   median (spatial median), sweep (full-sweep SAH, default) or\n"
    "                   binned (binned SAH)\n"
    "  --bins N         bins for --builder binned, 2..256 (default 32)\n"
    "  --collapse       SAH-collapse subtrees into multi-triangle leaves after building\n"
    "  --max-leaf N     largest leaf the collapse may make (default 8)\n"
    "  --ct X, --ci Y   SAH traversal and intersection costs (default 3 and 2)\n"
    "  --repeat N       build N times from scratch and report the median build time\n"
    "  --threads N      build on N threads, 1..64 (default 1; render builds on its own\n"
    "                   threads); the tree is the same for any N\n"
    "  --json           print one JSON object instead of the text report\n"
    "\n"
    "optimize options (and --builder, --bins, --ct, --ci, --json as for build):\n"
    "  --select NAME    how batches are picked: combined (default; M_sum * M_min * M_area),\n"
    "                   area (largest surface area) or random\n"
    "  --batch F        share of the inner nodes per batch, in (0, 1] (default 0.01)\n"
    "  --converge N     stop after N batches without a new best cost; 0 = off, which needs\n"
    "                   --time-limit or --max-batches (default 20)\n"
    "  --random-after N switch to random selection after N batches without a new best;\n"
    "                   0 = never (default 5)\n"
    "  --time-limit S   stop after S seconds; 0 = no limit (default)\n"
    "  --max-batches N  stop after N batches; 0 = no limit (default)\n"
    "  --target-cost C  stop once the SAH cost is at or below C\n"
    "  --seed N         seed of the random selection (default 1); same seed, same tree\n"
    "  --collapse       SAH-collapse the optimized tree (cap --max-leaf, default 8). The\n"
    "                   optimizer then also tracks the collapsed cost of every batch,\n"
    "                   --target-cost is compared with that collapsed cost, the tree with\n"
    "                   the best collapsed cost is the one kept, and the reported costs are\n"
    "                   collapsed costs (before = the built tree, collapsed)\n"
    "  --trace FILE     write every batch (batch,seconds,cost,best_cost,collapsed_cost,\n"
    "                   nodes_moved) as CSV, or as a JSON array for a .json name\n"
    "  --json           the report as one JSON object, with a trace of at most 300 points\n"
    "  --parallel       the batch-parallel optimizer: each batch's searches run on the\n"
    "                   tree as it was at the batch's start, then the moves are applied in\n"
    "                   order (a conflicting one is searched again); not the default\n"
    "  --threads N      threads for it, 1..64 (default 1); N >= 2 implies --parallel. The\n"
    "                   tree never depends on N: --parallel --threads 1 and --threads 2 give\n"
    "                   the same result (the sequential default gives another)\n",
    "\n"
    "convert options:\n"
    "  -o SCENE.pov     the scene to write (written to SCENE.pov.tmp, then renamed)\n"
    "  --normals        add area-weighted vertex normals (smooth shading)\n"
    "  --width W, --height H  the image the camera is framed for (default 640 x 480)\n"
    "\n"
    "generate options (kinds: room, far, far6, slivers, coplanar, hairball, axis, contact,\n"
    "  nearlight, sharedvert, scaledclose, coplanarcolor, smoothnormals, distant,\n"
    "  deepunion, random; far is at 1e5 from the origin, far6 at 1e6):\n"
    "  -o SCENE.pov     the scene to write\n"
    "  --seed N         seed of the random placement (default 1); same seed, same file\n"
    "  --size N         detail: sphere segments (room), grid cells per side (far, far6,\n"
    "                   nearlight, sharedvert, scaledclose, smoothnormals, distant),\n"
    "                   triangles (slivers, coplanar, hairball), corridor segments\n"
    "                   (axis), objects (contact), quads (coplanarcolor), nesting depth\n"
    "                   (deepunion), shape detail (random)\n"
    "\n"
    "render options (and the build and optimize options; builder binned unless optimizing,\n"
    "then sweep; when optimizing, the initial tree renders too, for an identical image):\n"
    "  -o OUT.exr       the image: half RGB, ZIP, linear; OUT.png next to it is an sRGB\n"
    "                   preview\n"
    "  --width W, --height H  image size (default 320 x 240; the camera sets the aspect)\n"
    "  --threads N      render threads (default: all cores); the image never depends on N\n"
    "  --reference R    compare with POV-Ray (R = povray: rendered to OUT_povray.exr with\n"
    "                   the reference command) or an image file; writes diff.exr next to\n"
    "                   OUT and exits 1 when the comparison FAILs\n"
    "  --report FILE    timings, ray counts, tree and comparison as JSON\n"
    "  --objective O    what the optimizer aims at: rays (default: the SAH's moves, and the\n"
    "                   tree kept is the checkpoint whose sampled ray cost is lowest), sah\n"
    "                   (the lowest SAH cost) or sah-ep (the SAH mixed with where the\n"
    "                   sampled rays end). Checkpoints: batches 0-4, 6, 8, 16, 32, ... and\n"
    "                   the last. Whatever the objective, the initial and the optimized tree\n"
    "                   are priced on the sample and the cheaper one is traced for the\n"
    "                   output (tree_used in the report)\n"
    "  --sample-stride N  the sampled rays: every Nth pixel in x and y and their shadow\n"
    "                   rays (default 8)\n"
    "  --render-repeat N  render each tree N times, in the order A B B A ...; the median\n"
    "                   times count (default 3 when optimizing: one render each puts the\n"
    "                   first about 7% behind; else 1)\n"
    "\n"
    "batch options: see 'bvhopt batch --help'\n"
    "\n"
    "Scene files: a POV-Ray 3.7 scene (NAME.pov: its triangles in world space), or OBJ,\n"
    "PLY, glTF and the other formats assimp reads, optionally gzipped (NAME.obj.gz).\n"
    "Exit status: 0 ok, 1 bad input file, 2 bad command line, 3 internal\n"
    "error. Errors are one line on stderr, starting with \"bvhopt: \".\n",
};

static int cli_help(int argc, char **argv, const job_cli_io *io) {
    (void)argc;
    (void)argv;
    job__cli_print(io, "usage: bvhopt COMMAND [ARGS]\n\ncommands:\n");
    for (size_t c = 0; c < N_COMMANDS; ++c) {
        job__cli_print(io, "  %-9s %s\n", commands[c].name, commands[c].summary);
    }
    job__cli_print(io, "\n");
    for (size_t c = 0; c < N_COMMANDS; ++c) {
        job__cli_print(io, "  bvhopt %s%s%s\n", commands[c].name, *commands[c].synopsis ? " " : "",
                       commands[c].synopsis);
    }
    for (size_t i = 0; i < sizeof help_details / sizeof help_details[0]; ++i) {
        job__cli_print(io, "%s", help_details[i]);
    }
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
        if (strcmp(commands[c].name, name) == 0) {
            job__cli_print(io, "usage: bvhopt %s %s\n  %s (see 'bvhopt --help')\n", name,
                           commands[c].synopsis, commands[c].summary);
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
