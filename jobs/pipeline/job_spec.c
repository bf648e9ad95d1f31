/* job_spec from JSON, from query parameters and back to canonical JSON. One table of
 * fields drives all three, so a new setting is one row and every way in validates it
 * the same. */
#include "jobs/job_spec.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef enum field_kind {
    F_SCENE,     /* string */
    F_U32,       /* integer in [lo, hi] */
    F_U64,       /* integer in [lo, hi] (the seed) */
    F_INT,       /* integer in [lo, hi] (priority) */
    F_DOUBLE,    /* number in [lo, hi]; lo_open excludes lo */
    F_BOOL,      /* true / false */
    F_BUILDER,   /* median, sweep, binned */
    F_SELECT,    /* combined, area, random */
    F_REFERENCE, /* povray, none */
    F_INTERSECT, /* watertight, povray */
    F_OBJECTIVE, /* sah, sah-ep, rays */
} field_kind;

typedef struct field {
    const char *group; /* JSON object holding it; "" = top level */
    const char *name;  /* member and query key */
    field_kind kind;
    size_t offset;
    double lo, hi;
    bool lo_open;
} field;

#define OFF(m) offsetof(job_spec, m)

/* In canonical order. The bounds keep every job finite: a pixel cap and a triangle cap
 * of the daemon come on top (job_pipeline_limits). */
static const field fields[] = {
    {"", "scene", F_SCENE, OFF(scene), 0, 0, false},
    {"render", "width", F_U32, OFF(width), 1, 16384, false},
    {"render", "height", F_U32, OFF(height), 1, 16384, false},
    {"render", "threads", F_U32, OFF(threads), 0, 1024, false},
    {"render", "intersect", F_INTERSECT, OFF(intersect_povray), 0, 0, false},
    {"bvh", "builder", F_BUILDER, OFF(builder), 0, 0, false},
    {"bvh", "bins", F_U32, OFF(bins), 2, 256, false},
    {"bvh", "ct", F_DOUBLE, OFF(cost.ct), 0, 1e6, true},
    {"bvh", "ci", F_DOUBLE, OFF(cost.ci), 0, 1e6, true},
    {"bvh", "optimize", F_BOOL, OFF(optimize), 0, 0, false},
    {"bvh", "select", F_SELECT, OFF(select), 0, 0, false},
    {"bvh", "objective", F_OBJECTIVE, OFF(objective), 0, 0, false},
    {"bvh", "batch", F_DOUBLE, OFF(batch_fraction), 0, 1, true},
    {"bvh", "converge", F_U32, OFF(converge), 0, 1000000, false},
    {"bvh", "seed", F_U64, OFF(seed), 0, 9007199254740992.0, false},
    {"bvh", "collapse", F_BOOL, OFF(collapse), 0, 0, false},
    {"bvh", "max_leaf", F_U32, OFF(max_leaf), 1, 64, false},
    {"limits", "time_limit", F_DOUBLE, OFF(time_limit), 0, 86400, false},
    {"limits", "max_batches", F_U32, OFF(max_batches), 0, 100000000, false},
    {"limits", "target_cost", F_DOUBLE, OFF(target_cost), 0, 1e300, false},
    {"limits", "wall_seconds", F_DOUBLE, OFF(wall_seconds), 0, 604800, false},
    {"", "reference", F_REFERENCE, OFF(reference_povray), 0, 0, false},
    {"", "priority", F_INT, OFF(priority), 0, 100, false},
    {"artifacts", "bvh_bin", F_BOOL, OFF(artifact_bvh), 0, 0, false},
};

#define N_FIELDS (sizeof fields / sizeof fields[0])

static const char *const groups[] = {"render", "bvh", "limits", "artifacts"};

void job_spec_defaults(job_spec *spec) {
    memset(spec, 0, sizeof *spec);
    bvh_build_config build;
    bvh_build_config_defaults(&build);
    spec->builder = build.builder;
    spec->bins = build.n_bins;
    bvh_cost_params_defaults(&spec->cost);
    bvh_optimize_config opt;
    bvh_optimize_config_defaults(&opt);
    spec->optimize = true;
    spec->select = opt.select;
    spec->objective = JOB_OBJECTIVE_RAYS;
    spec->batch_fraction = opt.batch_fraction;
    spec->converge = opt.converge_batches;
    spec->seed = opt.seed;
    bvh_collapse_config collapse;
    bvh_collapse_config_defaults(&collapse);
    spec->collapse = true;
    spec->max_leaf = collapse.max_leaf_size;
    spec->time_limit = 10.0;
    spec->wall_seconds = 600.0;
    spec->width = 640;
    spec->height = 480;
    spec->priority = 50;
}

static const char *const objective_names[] = {"sah", "sah-ep", "rays"};

const char *job_objective_name(job_objective o) {
    return (unsigned)o < 3u ? objective_names[o] : "?";
}

bool job_objective_parse(const char *name, job_objective *out) {
    for (unsigned i = 0; name != NULL && i < 3u; ++i) {
        if (strcmp(name, objective_names[i]) == 0) {
            *out = (job_objective)i;
            return true;
        }
    }
    return false;
}

bool job_spec_scene_is_id(const char *scene) {
    if (scene == NULL || strlen(scene) != 64) {
        return false;
    }
    for (size_t i = 0; i < 64; ++i) {
        char c = scene[i];
        if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) {
            return false;
        }
    }
    return true;
}

bool job_spec_scene_name_is_valid(const char *name) {
    size_t n = name != NULL ? strlen(name) : 0;
    if (n == 0 || n > 64 || (n == 64 && !job_spec_scene_is_id(name))) {
        return false;
    }
    for (size_t i = 0; i < n; ++i) {
        char c = name[i];
        bool alnum = (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9');
        if (!(alnum || (i > 0 && (c == '_' || c == '-')))) {
            return false;
        }
    }
    return true;
}

/* "bvh.builder" or "scene", for messages. */
static const char *field_label(const field *f, char *buf, size_t size) {
    if (f->group[0] == '\0') {
        return f->name;
    }
    (void)snprintf(buf, size, "%s.%s", f->group, f->name);
    return buf;
}

static bo_status bad(const field *f, bo_error *err, const char *what, const char *got) {
    char label[64];
    return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: expected %s, got '%.64s'",
                        field_label(f, label, sizeof label), what, got);
}

static bo_status set_number(job_spec *spec, const field *f, double v, bool integral,
                            const char *text, bo_error *err) {
    char what[96];
    bool is_int = f->kind == F_U32 || f->kind == F_U64 || f->kind == F_INT;
    (void)snprintf(what, sizeof what, "%s in %s%g, %g]", is_int ? "an integer" : "a number",
                   f->lo_open ? "(" : "[", f->lo, f->hi);
    bool ok = isfinite(v) && v <= f->hi && (f->lo_open ? v > f->lo : v >= f->lo);
    if (!ok || (is_int && (!integral || v != floor(v)))) {
        return bad(f, err, what, text);
    }
    char *p = (char *)spec + f->offset;
    switch (f->kind) {
        case F_U32: {
            uint32_t u = (uint32_t)v;
            memcpy(p, &u, sizeof u);
            break;
        }
        case F_U64: {
            uint64_t u = (uint64_t)v;
            memcpy(p, &u, sizeof u);
            break;
        }
        case F_INT: {
            int i = (int)v;
            memcpy(p, &i, sizeof i);
            break;
        }
        default:
            memcpy(p, &v, sizeof v);
            break;
    }
    return BO_OK;
}

static bo_status set_bool(job_spec *spec, const field *f, bool v) {
    memcpy((char *)spec + f->offset, &v, sizeof v);
    return BO_OK;
}

/* Enums and the scene from their text. */
static bo_status set_text(job_spec *spec, const field *f, const char *s, bo_error *err) {
    char *p = (char *)spec + f->offset;
    switch (f->kind) {
        case F_SCENE:
            if (!job_spec_scene_name_is_valid(s)) {
                return bad(f, err,
                           "a scene id (64 hex characters) or a bundled scene name ([a-z0-9_-], "
                           "at most 63)",
                           s);
            }
            (void)snprintf(spec->scene, sizeof spec->scene, "%s", s);
            return BO_OK;
        case F_BUILDER: {
            bvh_builder b;
            if (!bvh_builder_parse(s, &b)) {
                return bad(f, err, "one of median, sweep, binned", s);
            }
            memcpy(p, &b, sizeof b);
            return BO_OK;
        }
        case F_SELECT: {
            bvh_select_measure m;
            if (!bvh_select_measure_parse(s, &m)) {
                return bad(f, err, "one of combined, area, random", s);
            }
            memcpy(p, &m, sizeof m);
            return BO_OK;
        }
        case F_OBJECTIVE: {
            job_objective o;
            if (!job_objective_parse(s, &o)) {
                return bad(f, err, "one of sah, sah-ep, rays", s);
            }
            memcpy(p, &o, sizeof o);
            return BO_OK;
        }
        case F_REFERENCE:
            if (strcmp(s, "povray") != 0 && strcmp(s, "none") != 0) {
                return bad(f, err, "povray or none", s);
            }
            return set_bool(spec, f, strcmp(s, "povray") == 0);
        case F_INTERSECT:
            if (strcmp(s, "povray") != 0 && strcmp(s, "watertight") != 0) {
                return bad(f, err, "watertight or povray", s);
            }
            return set_bool(spec, f, strcmp(s, "povray") == 0);
        default:
            return BO_ERR_INTERNAL;
    }
}

static bool is_text_kind(field_kind k) {
    return k == F_SCENE || k == F_BUILDER || k == F_SELECT || k == F_REFERENCE ||
           k == F_INTERSECT || k == F_OBJECTIVE;
}

static const field *find_field(const char *group, const char *name) {
    for (size_t i = 0; i < N_FIELDS; ++i) {
        if ((group == NULL || strcmp(fields[i].group, group) == 0) &&
            strcmp(fields[i].name, name) == 0) {
            return &fields[i];
        }
    }
    return NULL;
}

bo_status job_spec_set(job_spec *spec, const char *key, const char *value, bo_error *err) {
    const field *f = key != NULL ? find_field(NULL, key) : NULL;
    if (f == NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown job setting '%.64s'", key ? key : "");
    }
    if (value == NULL) {
        value = "";
    }
    if (is_text_kind(f->kind)) {
        return set_text(spec, f, value, err);
    }
    if (f->kind == F_BOOL) {
        bool t = strcmp(value, "true") == 0 || strcmp(value, "1") == 0;
        if (!t && strcmp(value, "false") != 0 && strcmp(value, "0") != 0) {
            return bad(f, err, "true or false", value);
        }
        return set_bool(spec, f, t);
    }
    errno = 0;
    char *end = NULL;
    double v = strtod(value, &end);
    if (value[0] == '\0' || end == NULL || *end != '\0' || errno == ERANGE) {
        v = (double)NAN;
    }
    /* Integers are written without a fraction or exponent. */
    bool integral = strspn(value, "0123456789") == strlen(value);
    return set_number(spec, f, v, integral, value, err);
}

/* One member of the JSON object (group may be ""). */
static bo_status set_json(job_spec *spec, const char *group, const char *name, json_t *v,
                          bo_error *err) {
    const field *f = find_field(group, name);
    if (f == NULL) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown member '%s%s%.64s'", group,
                            group[0] ? "." : "", name);
    }
    if (is_text_kind(f->kind)) {
        if (!json_is_string(v)) {
            return bad(f, err, "a string", "(not a string)");
        }
        return set_text(spec, f, json_string_value(v), err);
    }
    if (f->kind == F_BOOL) {
        if (!json_is_boolean(v)) {
            return bad(f, err, "true or false", "(not a boolean)");
        }
        return set_bool(spec, f, json_is_true(v));
    }
    if (!json_is_number(v)) {
        return bad(f, err, "a number", "(not a number)");
    }
    char text[64];
    double d = json_number_value(v);
    (void)snprintf(text, sizeof text, "%.17g", d);
    return set_number(spec, f, d, json_is_integer(v), text, err);
}

static bool is_group(const char *name) {
    for (size_t i = 0; i < sizeof groups / sizeof groups[0]; ++i) {
        if (strcmp(groups[i], name) == 0) {
            return true;
        }
    }
    return false;
}

static bo_status spec_from_object(json_t *root, job_spec *out, bo_error *err) {
    const char *key;
    json_t *value;
    json_object_foreach(root, key, value) {
        bo_status st = BO_OK;
        if (is_group(key)) {
            if (!json_is_object(value)) {
                return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: expected an object", key);
            }
            const char *k2;
            json_t *v2;
            json_object_foreach(value, k2, v2) {
                st = set_json(out, key, k2, v2, err);
                if (st != BO_OK) {
                    return st;
                }
            }
        } else {
            st = set_json(out, "", key, value, err);
        }
        if (st != BO_OK) {
            return st;
        }
    }
    if (out->scene[0] == '\0') {
        return bo_error_set(err, BO_ERR_INVALID_ARG,
                            "scene: required (a scene id from POST /v1/scenes or a bundled "
                            "scene name)");
    }
    return BO_OK;
}

bo_status job_spec_from_json(const char *json, size_t len, job_spec *out, bo_error *err) {
    job_spec_defaults(out);
    json_error_t jerr;
    json_t *root = json_loadb(json, len, JSON_REJECT_DUPLICATES, &jerr);
    if (root == NULL) {
        return bo_error_set(err, BO_ERR_PARSE, "job spec: invalid JSON at line %d column %d: %s",
                            jerr.line, jerr.column, jerr.text);
    }
    bo_status st = json_is_object(root)
                       ? spec_from_object(root, out, err)
                       : bo_error_set(err, BO_ERR_INVALID_ARG, "job spec: expected an object");
    json_decref(root);
    return st;
}

static json_t *field_json(const job_spec *spec, const field *f) {
    const char *p = (const char *)spec + f->offset;
    switch (f->kind) {
        case F_SCENE:
            return json_string(spec->scene);
        case F_U32: {
            uint32_t u;
            memcpy(&u, p, sizeof u);
            return json_integer((json_int_t)u);
        }
        case F_U64: {
            uint64_t u;
            memcpy(&u, p, sizeof u);
            return json_integer((json_int_t)u);
        }
        case F_INT: {
            int i;
            memcpy(&i, p, sizeof i);
            return json_integer(i);
        }
        case F_DOUBLE: {
            double d;
            memcpy(&d, p, sizeof d);
            return json_real(d);
        }
        case F_BOOL: {
            bool b;
            memcpy(&b, p, sizeof b);
            return json_boolean(b);
        }
        case F_BUILDER:
            return json_string(bvh_builder_name(spec->builder));
        case F_SELECT:
            return json_string(bvh_select_measure_name(spec->select));
        case F_OBJECTIVE:
            return json_string(job_objective_name(spec->objective));
        case F_REFERENCE:
            return json_string(spec->reference_povray ? "povray" : "none");
        case F_INTERSECT:
            return json_string(spec->intersect_povray ? "povray" : "watertight");
    }
    return NULL;
}

/* The canonical JSON of spec: every field, or (sparse) the scene and the fields whose
 * value is not the default's. */
static char *spec_json(const job_spec *spec, bool sparse) {
    job_spec defaults;
    job_spec_defaults(&defaults);
    json_t *root = json_object();
    bool ok = root != NULL;
    for (size_t i = 0; ok && i < N_FIELDS; ++i) {
        const field *f = &fields[i];
        if (sparse && f->kind != F_SCENE) {
            json_t *mine = field_json(spec, f), *dflt = field_json(&defaults, f);
            bool same = mine != NULL && dflt != NULL && json_equal(mine, dflt);
            json_decref(mine);
            json_decref(dflt);
            if (same) {
                continue;
            }
        }
        json_t *dst = root;
        if (f->group[0] != '\0') {
            dst = json_object_get(root, f->group);
            if (dst == NULL) {
                ok = json_object_set_new(root, f->group, json_object()) == 0;
                dst = json_object_get(root, f->group);
            }
        }
        ok = ok && dst != NULL && json_object_set_new(dst, f->name, field_json(spec, f)) == 0;
    }
    char *text = ok ? json_dumps(root, JSON_COMPACT | JSON_PRESERVE_ORDER) : NULL;
    json_decref(root);
    return text;
}

char *job_spec_to_json(const job_spec *spec) {
    return spec_json(spec, false);
}

char *job_spec_identity_json(const job_spec *spec) {
    return spec_json(spec, true);
}
