/* `bvhopt generate KIND -o SCENE.pov [--seed N] [--size N]`: write one of the stiff test
 * scenes of pov_generate.h, atomically. */
#include "cli_internal.h"
#include "file_atomic.h"
#include "pov_generate.h"

#include <inttypes.h>
#include <string.h>

#define CMD "generate"

typedef struct generate_options {
    const char *kind_name;
    const char *out;
    const char *size_text; /* NULL: the kind's default */
    uint64_t seed;
} generate_options;

static int missing_value(const job_cli_io *io, const char *option) {
    return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": %s needs a value", option);
}

/* Returns -1 when the options are fine, else the exit status (help included). */
static int parse_generate_options(int argc, char **argv, const job_cli_io *io,
                                  generate_options *o) {
    o->seed = 1;
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        const char *v = NULL;
        int rc = -1;
        if (job__cli_option(argc, argv, &i, "-o", &v)) {
            if (!v || !*v) {
                return missing_value(io, "-o");
            }
            o->out = v;
        } else if (job__cli_option(argc, argv, &i, "--seed", &v)) {
            if (!v) {
                return missing_value(io, "--seed");
            }
            if (!job__cli_parse_u64(v, 0, UINT64_MAX, &o->seed)) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --seed must be an integer >= 0, got '%s'", v);
            }
        } else if (job__cli_option(argc, argv, &i, "--size", &v)) {
            if (!v) {
                return missing_value(io, "--size");
            }
            o->size_text = v;
        } else if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            job__cli_print_usage(io, CMD);
            return JOB_CLI_EXIT_OK;
        } else if ((rc = job__cli_file_argument(CMD, io, arg, &o->kind_name)) >= 0) {
            return rc;
        }
    }
    if (!o->kind_name || !o->out) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": missing %s (usage: bvhopt " CMD " KIND -o SCENE.pov "
                                 "[--seed N] [--size N])",
                             o->kind_name ? "-o SCENE.pov" : "KIND");
    }
    return -1;
}

/* The kind and size, checked; returns -1 when fine, else the exit status. */
static int resolve_kind(const job_cli_io *io, const generate_options *o, pov__gen_kind *kind,
                        uint32_t *size) {
    if (!pov__gen_kind_parse(o->kind_name, kind)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": unknown KIND '%s' (expected room, far, far6, slivers, "
                                 "coplanar, hairball, axis, contact, nearlight, sharedvert, "
                                 "scaledclose, coplanarcolor, smoothnormals, distant, "
                                 "deepunion or random)",
                             o->kind_name);
    }
    uint32_t lo = 0, hi = 0, def = 0;
    pov__gen_size_range(*kind, &lo, &hi, &def);
    *size = def;
    if (o->size_text && !job__cli_parse_u32(o->size_text, lo, hi, size)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD " %s: --size must be an integer in %u..%u, got '%s'", o->kind_name,
                             lo, hi, o->size_text);
    }
    return -1;
}

int job__cli_generate(int argc, char **argv, const job_cli_io *io) {
    generate_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_generate_options(argc, argv, io, &o);
    pov__gen_kind kind = POV_GEN_ROOM;
    uint32_t size = 0;
    if (rc < 0) {
        rc = resolve_kind(io, &o, &kind, &size);
    }
    if (rc >= 0) {
        return rc;
    }
    bo_error err;
    bo_error_clear(&err);
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(o.out, &f, &err);
    if (st == BO_OK) {
        st = pov__generate(job__file_atomic_stream(f), kind, o.seed, size, &err);
        if (st == BO_OK) {
            st = job__file_atomic_commit(f, &err);
        } else {
            job__file_atomic_abort(f);
        }
    }
    if (st != BO_OK) {
        return job__cli_fail_error(io, &err);
    }
    job__cli_print(io, "wrote %s: %s, seed %" PRIu64 ", size %u, %" PRIu64 " triangles\n", o.out,
                   pov__gen_kind_name(kind), o.seed, size, pov__gen_triangles(kind, o.seed, size));
    return JOB_CLI_EXIT_OK;
}
