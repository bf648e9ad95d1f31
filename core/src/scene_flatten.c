/* scene_flatten: every instance's triangles in world space, as one core mesh. */
#include "core/scene.h"

#include <math.h>
#include <stdlib.h>

uint64_t scene_count_triangles(const scene *s) {
    uint64_t n = 0;
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        n += s->meshes[s->instances[i].mesh_idx].n_triangles;
    }
    return n;
}

/* Writes the instance's vertices, world space, to pos. Returns false on a non-finite one. */
static bool emit_vertices(const scene_instance *in, const scene_mesh *m, float *pos) {
    for (uint32_t v = 0; v < m->n_vertices; ++v) {
        double p[3];
        if (m->positions_f64) {
            for (int k = 0; k < 3; ++k) {
                p[k] = m->positions_f64[3 * (size_t)v + (size_t)k];
            }
        } else {
            for (int k = 0; k < 3; ++k) {
                p[k] = (double)m->positions[3 * (size_t)v + (size_t)k];
            }
            mat4_apply_point(&in->transform, p, p);
        }
        for (int k = 0; k < 3; ++k) {
            float f = (float)p[k];
            if (!isfinite(f)) {
                return false;
            }
            pos[3 * (size_t)v + (size_t)k] = f;
        }
    }
    return true;
}

bo_status scene_flatten(const scene *s, mesh **out, uint32_t *tri_instance, bo_error *err) {
    *out = NULL;
    uint64_t n_tris = 0, n_verts = 0;
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_mesh *m = &s->meshes[s->instances[i].mesh_idx];
        n_tris += m->n_triangles;
        n_verts += m->n_vertices;
    }
    if (n_tris > UINT32_MAX || n_verts > UINT32_MAX) {
        return bo_error_set(err, BO_ERR_LIMIT,
                            "scene has %llu triangles and %llu vertices; a mesh holds at most "
                            "2^32-1 of each",
                            (unsigned long long)n_tris, (unsigned long long)n_verts);
    }
    bo_status st = BO_OK;
    float *pos = malloc(sizeof *pos * 3 * ((size_t)n_verts + 1));
    uint32_t *idx = malloc(sizeof *idx * 3 * ((size_t)n_tris + 1));
    if (!pos || !idx) {
        st = bo_error_set(err, BO_ERR_NOMEM, "scene_flatten: cannot allocate %llu triangles",
                          (unsigned long long)n_tris);
        goto done;
    }
    size_t v_base = 0, t_base = 0;
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        const scene_instance *in = &s->instances[i];
        const scene_mesh *m = &s->meshes[in->mesh_idx];
        if (!emit_vertices(in, m, pos + 3 * v_base)) {
            st = bo_error_set(err, BO_ERR_INVALID_ARG,
                              "instance %u: a transformed vertex is not finite in float", i);
            goto done;
        }
        for (uint32_t t = 0; t < m->n_triangles; ++t) {
            for (int k = 0; k < 3; ++k) {
                idx[3 * (t_base + t) + (size_t)k] =
                    (uint32_t)(v_base + m->indices[3 * (size_t)t + (size_t)k]);
            }
            if (tri_instance) {
                tri_instance[t_base + t] = i;
            }
        }
        v_base += m->n_vertices;
        t_base += m->n_triangles;
    }
    st = mesh_create(pos, (uint32_t)n_verts, idx, (uint32_t)n_tris, out, err);
done:
    free(pos);
    free(idx);
    return st;
}
