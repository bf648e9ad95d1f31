/* Scene model -> JSON, exhaustively: every field of every struct, so a golden file pins
 * the whole parse result. Floats are written as doubles (exact for float data). */
#include "scene_json.h"

#include <stddef.h>

static json_t *vec(const double *v, size_t n) {
    json_t *a = json_array();
    for (size_t i = 0; a && i < n; ++i) {
        json_array_append_new(a, json_real(v[i]));
    }
    return a;
}

static json_t *fvec3s(const float *v, uint32_t n) {
    json_t *a = json_array();
    for (uint32_t i = 0; a && i < n; ++i) {
        double d[3] = {(double)v[3 * i], (double)v[3 * i + 1], (double)v[3 * i + 2]};
        json_array_append_new(a, vec(d, 3));
    }
    return a;
}

static json_t *uvec3s(const uint32_t *v, uint32_t n) {
    json_t *a = json_array();
    for (uint32_t i = 0; a && i < n; ++i) {
        json_t *t = json_pack("[III]", (json_int_t)v[3 * i], (json_int_t)v[3 * i + 1],
                              (json_int_t)v[3 * i + 2]);
        json_array_append_new(a, t);
    }
    return a;
}

static json_t *mat(const mat4 *m) {
    json_t *a = json_array();
    for (int r = 0; a && r < 4; ++r) {
        json_array_append_new(a, vec(m->m[r], 4));
    }
    return a;
}

static const char *kind_name(scene_mesh_kind k) {
    switch (k) {
        case SCENE_MESH_MESH2: return "mesh2";
        case SCENE_MESH_MESH: return "mesh";
        case SCENE_MESH_TRIANGLE: return "triangle";
        case SCENE_MESH_SMOOTH_TRIANGLE: return "smooth_triangle";
    }
    return "?";
}

static json_t *mesh_json(const scene_mesh *m) {
    json_t *o = json_object();
    json_object_set_new(o, "kind", json_string(kind_name(m->kind)));
    json_object_set_new(o, "positions", fvec3s(m->positions, m->n_vertices));
    json_object_set_new(o, "indices", uvec3s(m->indices, m->n_triangles));
    if (m->normals) {
        json_object_set_new(o, "normals", fvec3s(m->normals, m->n_normals));
        json_object_set_new(o, "normal_indices", uvec3s(m->normal_indices, m->n_triangles));
    }
    if (m->materials) {
        json_t *a = json_array();
        for (uint32_t t = 0; t < m->n_triangles; ++t) {
            json_array_append_new(a, m->materials[t] == SCENE_MATERIAL_INHERIT
                                         ? json_null()
                                         : json_integer(m->materials[t]));
        }
        json_object_set_new(o, "materials", a);
    }
    json_t *flags = json_array();
    for (uint32_t t = 0; t < m->n_triangles; ++t) {
        const char *f = "smooth";
        uint8_t fl = m->tri_flags[t];
        if (fl == SCENE_TRI_FLAT) {
            f = "flat";
        } else if (fl == (SCENE_TRI_FLAT | SCENE_TRI_DEGENERATE)) {
            f = "flat,degenerate";
        } else if (fl == SCENE_TRI_DEGENERATE) {
            f = "smooth,degenerate";
        }
        json_array_append_new(flags, json_string(f));
    }
    json_object_set_new(o, "flags", flags);
    if (m->positions_f64) {
        json_object_set_new(o, "positions_f64", vec(m->positions_f64, 9));
    }
    if (m->normals_f64) {
        json_object_set_new(o, "normals_f64", vec(m->normals_f64, 9));
    }
    return o;
}

static json_t *camera_json(const scene *s) {
    const scene_camera *c = &s->camera;
    json_t *o = json_object();
    json_object_set_new(o, "given", json_boolean(s->has_camera));
    json_object_set_new(o, "location", vec(c->location, 3));
    json_object_set_new(o, "direction", vec(c->direction, 3));
    json_object_set_new(o, "up", vec(c->up, 3));
    json_object_set_new(o, "right", vec(c->right, 3));
    json_object_set_new(o, "sky", vec(c->sky, 3));
    json_object_set_new(o, "look_at", c->has_look_at ? vec(c->look_at, 3) : json_null());
    json_object_set_new(o, "angle", c->has_angle ? json_real(c->angle) : json_null());
    json_object_set_new(o, "transform", mat(&c->transform));
    scene_camera_view v;
    if (scene_camera_resolve(c, &v, NULL) == BO_OK) {
        json_t *r = json_object();
        json_object_set_new(r, "location", vec(v.location, 3));
        json_object_set_new(r, "direction", vec(v.direction, 3));
        json_object_set_new(r, "up", vec(v.up, 3));
        json_object_set_new(r, "right", vec(v.right, 3));
        json_object_set_new(r, "sky_parallel", json_boolean(v.sky_parallel));
        json_object_set_new(o, "resolved", r);
    }
    return o;
}

json_t *scene_test_to_json(const scene *s, const scene_warnings *w) {
    json_t *o = json_object();
    if (!o) {
        return NULL;
    }
    json_object_set_new(o, "version", s->has_version ? json_real(s->version) : json_null());
    json_object_set_new(o, "assumed_gamma",
                        s->has_assumed_gamma ? json_real(s->assumed_gamma) : json_null());
    json_object_set_new(o, "background", s->has_background ? vec(s->background, 3) : json_null());
    json_object_set_new(o, "ambient_light", vec(s->ambient_light, 3));
    json_object_set_new(o, "camera", camera_json(s));
    json_t *lights = json_array();
    for (uint32_t i = 0; i < s->n_lights; ++i) {
        const scene_light *l = &s->lights[i];
        json_t *j = json_object();
        json_object_set_new(j, "position", vec(l->position, 3));
        json_object_set_new(j, "colour", vec(l->colour, 3));
        json_object_set_new(j, "fade_distance", json_real(l->fade_distance));
        json_object_set_new(j, "fade_power", json_real(l->fade_power));
        json_object_set_new(j, "shadowless", json_boolean(l->shadowless));
        json_array_append_new(lights, j);
    }
    json_object_set_new(o, "lights", lights);
    json_t *mats = json_array();
    for (uint32_t i = 0; i < s->n_materials; ++i) {
        const scene_material *m = &s->materials[i];
        json_t *j = json_object();
        json_object_set_new(j, "pigment", vec(m->pigment, 3));
        json_object_set_new(j, "ambient", vec(m->ambient, 3));
        json_object_set_new(j, "diffuse", json_real(m->diffuse));
        json_object_set_new(j, "brilliance", json_real(m->brilliance));
        json_object_set_new(j, "phong", json_real(m->phong));
        json_object_set_new(j, "phong_size", json_real(m->phong_size));
        json_object_set_new(j, "specular", json_real(m->specular));
        json_object_set_new(j, "roughness_inv", json_real(m->roughness_inv));
        json_array_append_new(mats, j);
    }
    json_object_set_new(o, "materials", mats);
    json_t *meshes = json_array();
    for (uint32_t i = 0; i < s->n_meshes; ++i) {
        json_array_append_new(meshes, mesh_json(&s->meshes[i]));
    }
    json_object_set_new(o, "meshes", meshes);
    json_t *insts = json_array();
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_instance *in = &s->instances[i];
        json_t *j = json_object();
        json_object_set_new(j, "mesh", json_integer(in->mesh_idx));
        json_object_set_new(j, "material", json_integer(in->material_idx));
        json_object_set_new(j, "object", json_integer(in->object_idx));
        json_object_set_new(j, "no_shadow", json_boolean(in->no_shadow));
        json_object_set_new(j, "transform", mat(&in->transform));
        json_array_append_new(insts, j);
    }
    json_object_set_new(o, "instances", insts);
    json_object_set_new(o, "n_objects", json_integer(s->n_objects));
    json_t *warns = json_array();
    for (size_t i = 0; w && i < scene_warnings_count(w); ++i) {
        const scene_warning *x = scene_warnings_get(w, i);
        json_array_append_new(warns, json_pack("{s:s, s:I, s:I, s:s}", "file", x->file, "line",
                                               (json_int_t)x->line, "column",
                                               (json_int_t)x->column, "message", x->message));
    }
    json_object_set_new(o, "warnings", warns);
    return o;
}
