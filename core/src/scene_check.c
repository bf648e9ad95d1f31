/* scene_check: every invariant scene.h promises, checked from scratch (tests, fuzzers). */
#include "core/scene.h"

#include <math.h>

static bool finite_n(const double *v, int n) {
    for (int i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return false;
        }
    }
    return true;
}

static bool unit_f(double x, double y, double z) {
    return fabs(sqrt(x * x + y * y + z * z) - 1.0) <= 1e-6;
}

static bo_status check_mesh(const scene *s, uint32_t mi, bo_error *err) {
    const scene_mesh *m = &s->meshes[mi];
    bool plain = m->kind == SCENE_MESH_TRIANGLE || m->kind == SCENE_MESH_SMOOTH_TRIANGLE;
    if ((uint32_t)m->kind > SCENE_MESH_SMOOTH_TRIANGLE) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: unknown kind %d", mi, m->kind);
    }
    if ((m->n_vertices && !m->positions) || (m->n_triangles && (!m->indices || !m->tri_flags))) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: missing arrays", mi);
    }
    if ((m->n_normals != 0) != (m->normals != NULL) ||
        (m->n_normals != 0 && m->n_triangles && !m->normal_indices)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: inconsistent normals", mi);
    }
    for (uint32_t v = 0; v < 3 * m->n_vertices; ++v) {
        if (!isfinite(m->positions[v])) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: vertex %u not finite", mi,
                                v / 3);
        }
    }
    for (uint32_t n = 0; n < m->n_normals; ++n) {
        const float *f = m->normals + 3 * (size_t)n;
        double x = (double)f[0], y = (double)f[1], z = (double)f[2];
        /* A plain smooth_triangle's normals keep the length a rotate or matrix gave
         * them (POV-Ray does not renormalize); they are only finite and not zero. */
        bool ok = plain ? isfinite(x) && isfinite(y) && isfinite(z) && (x != 0.0 || y != 0.0 ||
                                                                        z != 0.0)
                        : unit_f(x, y, z);
        if (!ok) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: normal %u not unit", mi, n);
        }
    }
    for (uint32_t t = 0; t < m->n_triangles; ++t) {
        for (int k = 0; k < 3; ++k) {
            if (m->indices[3 * (size_t)t + (size_t)k] >= m->n_vertices ||
                (m->normal_indices && m->normal_indices[3 * (size_t)t + (size_t)k] >= m->n_normals)) {
                return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: triangle %u index out of range",
                                    mi, t);
            }
        }
        if (m->materials && m->materials[t] != SCENE_MATERIAL_INHERIT &&
            m->materials[t] >= s->n_materials) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: triangle %u material out of range",
                                mi, t);
        }
        if (m->tri_flags[t] & ~(SCENE_TRI_FLAT | SCENE_TRI_DEGENERATE)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: triangle %u unknown flags", mi, t);
        }
    }
    if (plain) {
        bool smooth = m->kind == SCENE_MESH_SMOOTH_TRIANGLE;
        if (m->n_triangles != 1 || m->n_vertices != 3 || !m->positions_f64 ||
            !finite_n(m->positions_f64, 9) || smooth != (m->normals_f64 != NULL) ||
            (smooth && !finite_n(m->normals_f64, 9))) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: malformed plain triangle", mi);
        }
        bool flat = (m->tri_flags[0] & SCENE_TRI_FLAT) != 0;
        if (flat == smooth) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: plain triangle flat flag wrong",
                                mi);
        }
    } else if (m->positions_f64 || m->normals_f64) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "mesh %u: f64 data on a mesh", mi);
    }
    return BO_OK;
}

static bo_status check_material(const scene_material *m, uint32_t i, bo_error *err) {
    if (!finite_n(m->pigment, 3) || !finite_n(m->ambient, 3) || !isfinite(m->diffuse) ||
        !isfinite(m->brilliance) || !isfinite(m->phong) || !isfinite(m->phong_size) ||
        !isfinite(m->specular) || !isfinite(m->roughness_inv)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "material %u: non-finite value", i);
    }
    return BO_OK;
}

bo_status scene_check(const scene *s, bo_error *err) {
    for (uint32_t i = 0; i < s->n_meshes; ++i) {
        bo_status st = check_mesh(s, i, err);
        if (st != BO_OK) {
            return st;
        }
    }
    for (uint32_t i = 0; i < s->n_materials; ++i) {
        bo_status st = check_material(&s->materials[i], i, err);
        if (st != BO_OK) {
            return st;
        }
    }
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_instance *in = &s->instances[i];
        mat4 inv;
        if (in->mesh_idx >= s->n_meshes || in->material_idx >= s->n_materials ||
            in->object_idx >= s->n_objects) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "instance %u: reference out of range", i);
        }
        if (!finite_n(&in->transform.m[0][0], 16) || !mat4_invert(&in->transform, &inv)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "instance %u: singular transform", i);
        }
    }
    for (uint32_t i = 0; i < s->n_lights; ++i) {
        const scene_light *l = &s->lights[i];
        if (!finite_n(l->position, 3) || !finite_n(l->colour, 3) || !isfinite(l->fade_distance) ||
            !isfinite(l->fade_power)) {
            return bo_error_set(err, BO_ERR_INVALID_ARG, "light %u: non-finite value", i);
        }
    }
    const scene_camera *c = &s->camera;
    if (!finite_n(c->location, 3) || !finite_n(c->direction, 3) || !finite_n(c->up, 3) ||
        !finite_n(c->right, 3) || !finite_n(c->sky, 3) || !finite_n(c->look_at, 3) ||
        !isfinite(c->angle) || !finite_n(s->background, 3) || !finite_n(s->ambient_light, 3) ||
        !isfinite(s->assumed_gamma)) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "camera or global settings: non-finite value");
    }
    return BO_OK;
}
