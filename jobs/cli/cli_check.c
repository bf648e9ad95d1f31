/* `bvhopt check SCENE.pov [-L DIR]... [--json]`: parse a POV-Ray scene and print what it
 * holds (objects, instances, meshes, triangles, lights, materials, the camera as POV-Ray
 * resolves it, warnings with their positions), as text or as one JSON object. A scene
 * error is the one stderr line "bvhopt: file:line:column: message" and exit status 1. */
#include "cli_internal.h"
#include "json_put.h"
#include "scene_load.h"

#include <jansson.h>
#include <stdlib.h>
#include <string.h>

#define CMD "check"

typedef struct check_options {
    const char *path;
    job__library_paths lib;
    bool json;
} check_options;

/* What the summary reports, counted once. */
typedef struct check_summary {
    uint64_t triangles;        /* over all instances: what a BVH of the scene holds */
    uint64_t stored_triangles; /* over the meshes, each once */
    uint64_t degenerate;       /* over all instances: kept but never hit */
    uint64_t vertices;         /* over all instances */
    uint32_t n_by_kind[4];     /* meshes per scene_mesh_kind */
    uint32_t n_shadowless;
    scene_camera_view view; /* the camera as resolved */
    double parse_seconds;
} check_summary;

static const char *const kind_names[4] = {"mesh2", "mesh", "triangle", "smooth_triangle"};

/* Returns -1 when the options are fine, else the exit status (help included). */
static int parse_check_options(int argc, char **argv, const job_cli_io *io, check_options *o) {
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        int rc = job__cli_library_option(CMD, argc, argv, &i, io, &o->lib);
        if (rc >= 0) {
            if (rc != 0) {
                return rc;
            }
        } else if (strcmp(arg, "--json") == 0) {
            o->json = true;
        } else if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            job__cli_print_usage(io, CMD);
            return JOB_CLI_EXIT_OK;
        } else if ((rc = job__cli_file_argument(CMD, io, arg, &o->path)) >= 0) {
            return rc;
        }
    }
    if (!o->path) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": missing SCENE (usage: bvhopt " CMD " SCENE.pov [-L DIR]... "
                                 "[--json])");
    }
    return -1;
}

static bo_status summarise(const scene *s, check_summary *sum, bo_error *err) {
    sum->triangles = scene_count_triangles(s);
    for (uint32_t m = 0; m < s->n_meshes; ++m) {
        sum->stored_triangles += s->meshes[m].n_triangles;
        unsigned kind = (unsigned)s->meshes[m].kind;
        if (kind < 4) {
            sum->n_by_kind[kind] += 1;
        }
    }
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_mesh *m = &s->meshes[s->instances[i].mesh_idx];
        sum->vertices += m->n_vertices;
        for (uint32_t t = 0; t < m->n_triangles; ++t) {
            sum->degenerate += (m->tri_flags[t] & SCENE_TRI_DEGENERATE) != 0;
        }
    }
    for (uint32_t l = 0; l < s->n_lights; ++l) {
        sum->n_shadowless += s->lights[l].shadowless;
    }
    /* The parser has resolved the camera once already, so this cannot fail for a
     * parsed scene; a failure would be a bug. */
    bo_status st = scene_camera_resolve(&s->camera, &sum->view, err);
    if (st != BO_OK) {
        return bo_error_set(err, BO_ERR_INTERNAL, "the parsed camera does not resolve");
    }
    return BO_OK;
}

static void print_vec(const job_cli_io *io, const char *name, const double v[3]) {
    /* + 0.0 prints -0 as 0. */
    job__cli_print(io, "%s <%.9g, %.9g, %.9g>", name, v[0] + 0.0, v[1] + 0.0, v[2] + 0.0);
}

static void print_text(const job_cli_io *io, const check_options *o, const scene *s,
                       const check_summary *sum, const scene_warnings *w) {
    job__cli_print(io, "scene:      %s\n", o->path);
    job__cli_print(io, "version:    ");
    if (s->has_version) {
        job__cli_print(io, "%g", s->version);
    } else {
        job__cli_print(io, "not given");
    }
    if (s->has_assumed_gamma) {
        job__cli_print(io, ", assumed_gamma %g\n", s->assumed_gamma);
    } else {
        job__cli_print(io, ", no assumed_gamma\n");
    }
    job__cli_print(io, "objects:    %u (%u instances)\n", s->n_objects, s->n_instances);
    job__cli_print(io, "meshes:     %u (", s->n_meshes);
    for (int k = 0; k < 4; ++k) {
        job__cli_print(io, "%s%u %s", k ? ", " : "", sum->n_by_kind[k], kind_names[k]);
    }
    job__cli_print(io, ")\n");
    job__cli_print(io, "triangles:  %llu (%llu degenerate), %llu vertices; %llu stored\n",
                   (unsigned long long)sum->triangles, (unsigned long long)sum->degenerate,
                   (unsigned long long)sum->vertices, (unsigned long long)sum->stored_triangles);
    job__cli_print(io, "lights:     %u (%u shadowless)\n", s->n_lights, sum->n_shadowless);
    job__cli_print(io, "materials:  %u\n", s->n_materials);
    job__cli_print(io, "camera:     %s,", s->has_camera ? "as resolved" : "POV-Ray's default");
    print_vec(io, " location", sum->view.location);
    print_vec(io, ", direction", sum->view.direction);
    print_vec(io, ", up", sum->view.up);
    print_vec(io, ", right", sum->view.right);
    job__cli_print(io, "\n");
    if (s->has_background) {
        print_vec(io, "background: rgb", s->background);
        job__cli_print(io, "\n");
    } else {
        job__cli_print(io, "background: none (transparent black)\n");
    }
    uint64_t total = scene_warnings_total(w);
    size_t n = scene_warnings_count(w);
    job__cli_print(io, "warnings:   %llu\n", (unsigned long long)total);
    for (size_t i = 0; i < n; ++i) {
        const scene_warning *x = scene_warnings_get(w, i);
        job__cli_print(io, "  %s:%u:%u: %s\n", x->file, x->line, x->column, x->message);
    }
    if (total > n) {
        job__cli_print(io, "  ... and %llu more\n", (unsigned long long)(total - n));
    }
    job__cli_print(io, "time:       parse %.4f s\n", sum->parse_seconds);
}

static json_t *vec_json(const double v[3]) {
    json_t *a = json_array();
    for (int k = 0; a && k < 3; ++k) {
        if (json_array_append_new(a, json_real(v[k])) != 0) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

/* A string that need not be UTF-8 (a file name): null when jansson refuses it. */
static json_t *name_json(const char *s) {
    json_t *j = json_string(s);
    return j ? j : json_null();
}

static json_t *camera_json(const scene *s, const check_summary *sum) {
    const scene_camera *c = &s->camera;
    json_t *o = json_object();
    bool ok = o && job__json_put(o, "given", json_boolean(s->has_camera));
    ok = ok && job__json_put(o, "location", vec_json(sum->view.location));
    ok = ok && job__json_put(o, "direction", vec_json(sum->view.direction));
    ok = ok && job__json_put(o, "up", vec_json(sum->view.up));
    ok = ok && job__json_put(o, "right", vec_json(sum->view.right));
    ok = ok && job__json_put(o, "angle", c->has_angle ? json_real(c->angle) : json_null());
    ok = ok && job__json_put(o, "look_at", c->has_look_at ? vec_json(c->look_at) : json_null());
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

static json_t *warnings_json(const scene_warnings *w) {
    json_t *a = json_array();
    for (size_t i = 0; a && i < scene_warnings_count(w); ++i) {
        const scene_warning *x = scene_warnings_get(w, i);
        json_t *o = json_object();
        bool ok = o && job__json_put(o, "file", name_json(x->file));
        ok = ok && job__json_put(o, "line", json_integer(x->line));
        ok = ok && job__json_put(o, "column", json_integer(x->column));
        ok = ok && job__json_put(o, "message", name_json(x->message));
        if (!ok) {
            json_decref(o);
        }
        if (!ok || json_array_append_new(a, o) != 0) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

/* The --json report: one object, keys in a fixed order. NULL when out of memory. */
static json_t *report_json(const check_options *opt, const scene *s, const check_summary *sum,
                           const scene_warnings *w) {
    json_t *o = json_object();
    bool ok = o && job__json_put(o, "file", name_json(opt->path));
    ok = ok && job__json_put(o, "version", s->has_version ? json_real(s->version) : json_null());
    ok = ok && job__json_put(o, "assumed_gamma",
                             s->has_assumed_gamma ? json_real(s->assumed_gamma) : json_null());
    ok = ok && job__json_put(o, "objects", json_integer(s->n_objects));
    ok = ok && job__json_put(o, "instances", json_integer(s->n_instances));
    ok = ok && job__json_put(o, "meshes", json_integer(s->n_meshes));
    for (int k = 0; k < 4; ++k) {
        char key[32];
        (void)snprintf(key, sizeof key, "%s_meshes", kind_names[k]);
        ok = ok && job__json_put(o, key, json_integer(sum->n_by_kind[k]));
    }
    ok = ok && job__json_put(o, "triangles", json_integer((json_int_t)sum->triangles));
    ok =
        ok && job__json_put(o, "stored_triangles", json_integer((json_int_t)sum->stored_triangles));
    ok = ok && job__json_put(o, "degenerate_triangles", json_integer((json_int_t)sum->degenerate));
    ok = ok && job__json_put(o, "vertices", json_integer((json_int_t)sum->vertices));
    ok = ok && job__json_put(o, "lights", json_integer(s->n_lights));
    ok = ok && job__json_put(o, "shadowless_lights", json_integer(sum->n_shadowless));
    ok = ok && job__json_put(o, "materials", json_integer(s->n_materials));
    ok = ok && job__json_put(o, "camera", camera_json(s, sum));
    ok = ok &&
         job__json_put(o, "background", s->has_background ? vec_json(s->background) : json_null());
    ok = ok && job__json_put(o, "parse_seconds", json_real(sum->parse_seconds));
    ok =
        ok && job__json_put(o, "warnings_total", json_integer((json_int_t)scene_warnings_total(w)));
    ok = ok && job__json_put(o, "warnings", warnings_json(w));
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

static int print_json(const job_cli_io *io, const check_options *opt, const scene *s,
                      const check_summary *sum, const scene_warnings *w) {
    return job__cli_print_json(io, report_json(opt, s, sum, w));
}

int job__cli_check(int argc, char **argv, const job_cli_io *io) {
    check_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_check_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    bo_error err;
    bo_error_clear(&err);
    scene_warnings *w = NULL;
    scene *s = NULL;
    check_summary sum;
    memset(&sum, 0, sizeof sum);
    bo_status st = scene_warnings_create(&w, &err);
    if (st == BO_OK) {
        double t0 = job__build_now_seconds();
        st = job__scene_load(o.path, &o.lib, &s, w, &err);
        sum.parse_seconds = job__build_now_seconds() - t0;
    }
    if (st == BO_OK) {
        st = summarise(s, &sum, &err);
    }
    if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else if (o.json) {
        rc = print_json(io, &o, s, &sum, w);
    } else {
        print_text(io, &o, s, &sum, w);
        rc = JOB_CLI_EXIT_OK;
    }
    scene_destroy(s);
    scene_warnings_destroy(w);
    return rc;
}
