/* Scene storage: creation, the append functions, material de-duplication, destruction. */
#include "core/scene.h"

#include <stdlib.h>
#include <string.h>

#define HASH_EMPTY UINT32_MAX

void scene_material_defaults(scene_material *m) {
    memset(m, 0, sizeof *m);
    for (int k = 0; k < 3; ++k) {
        m->ambient[k] = 0.1;
    }
    m->diffuse = 0.6;
    m->brilliance = 1.0;
    m->phong_size = 40.0;
    m->roughness_inv = 1.0 / 0.05;
}

bo_status scene_create(scene **out, bo_error *err) {
    scene *s = calloc(1, sizeof *s);
    *out = NULL;
    if (!s) {
        return bo_error_set(err, BO_ERR_NOMEM, "scene_create: out of memory");
    }
    scene_camera_defaults(&s->camera);
    for (int k = 0; k < 3; ++k) {
        s->ambient_light[k] = 1.0;
    }
    *out = s;
    return BO_OK;
}

void scene_mesh_free(scene_mesh *m) {
    if (!m) {
        return;
    }
    free(m->positions);
    free(m->indices);
    free(m->normals);
    free(m->normal_indices);
    free(m->materials);
    free(m->tri_flags);
    free(m->positions_f64);
    free(m->normals_f64);
    memset(m, 0, sizeof *m);
}

void scene_destroy(scene *s) {
    if (!s) {
        return;
    }
    for (uint32_t i = 0; i < s->n_meshes; ++i) {
        scene_mesh_free(&s->meshes[i]);
    }
    free(s->meshes);
    free(s->instances);
    free(s->lights);
    free(s->materials);
    free(s->material_hash);
    free(s);
}

/* Grows *arr (elements of `size` bytes) so that one more fits. */
static bool grow(void **arr, uint32_t n, uint32_t *cap, size_t size) {
    if (n < *cap) {
        return true;
    }
    if (*cap >= UINT32_MAX / 2) {
        return false;
    }
    uint32_t ncap = *cap ? *cap * 2 : 8;
    void *p = realloc(*arr, (size_t)ncap * size);
    if (!p) {
        return false;
    }
    *arr = p;
    *cap = ncap;
    return true;
}

bo_status scene_add_light(scene *s, const scene_light *l, bo_error *err) {
    if (!grow((void **)&s->lights, s->n_lights, &s->cap_lights, sizeof *s->lights)) {
        return bo_error_set(err, BO_ERR_NOMEM, "scene: cannot add light %u", s->n_lights);
    }
    s->lights[s->n_lights++] = *l;
    return BO_OK;
}

/* FNV-1a over the bytes: materials are compared bitwise, so hash them bitwise too. */
static uint32_t material_hash(const scene_material *m) {
    const unsigned char *b = (const unsigned char *)m;
    uint32_t h = 2166136261u;
    for (size_t i = 0; i < sizeof *m; ++i) {
        h = (h ^ b[i]) * 16777619u;
    }
    return h;
}

static void hash_insert(uint32_t *table, uint32_t cap, uint32_t h, uint32_t idx) {
    uint32_t slot = h & (cap - 1);
    while (table[slot] != HASH_EMPTY) {
        slot = (slot + 1) & (cap - 1);
    }
    table[slot] = idx;
}

/* Keeps the table at most half full. */
static bool hash_reserve(scene *s) {
    if ((uint64_t)(s->n_materials + 1) * 2 <= s->material_hash_cap) {
        return true;
    }
    uint32_t ncap = s->material_hash_cap ? s->material_hash_cap * 2 : 64;
    if (ncap == 0 || ncap > (UINT32_MAX >> 2)) {
        return false;
    }
    uint32_t *t = malloc(sizeof *t * (size_t)ncap);
    if (!t) {
        return false;
    }
    memset(t, 0xff, sizeof *t * (size_t)ncap);
    for (uint32_t i = 0; i < s->n_materials; ++i) {
        hash_insert(t, ncap, material_hash(&s->materials[i]), i);
    }
    free(s->material_hash);
    s->material_hash = t;
    s->material_hash_cap = ncap;
    return true;
}

bo_status scene_add_material(scene *s, const scene_material *m, uint32_t *idx, bo_error *err) {
    if (!hash_reserve(s)) {
        return bo_error_set(err, BO_ERR_NOMEM, "scene: cannot add material %u", s->n_materials);
    }
    uint32_t h = material_hash(m);
    uint32_t cap = s->material_hash_cap;
    for (uint32_t slot = h & (cap - 1); s->material_hash[slot] != HASH_EMPTY;
         slot = (slot + 1) & (cap - 1)) {
        uint32_t i = s->material_hash[slot];
        if (memcmp(&s->materials[i], m, sizeof *m) == 0) {
            *idx = i;
            return BO_OK;
        }
    }
    if (!grow((void **)&s->materials, s->n_materials, &s->cap_materials, sizeof *s->materials)) {
        return bo_error_set(err, BO_ERR_NOMEM, "scene: cannot add material %u", s->n_materials);
    }
    *idx = s->n_materials;
    s->materials[s->n_materials] = *m;
    hash_insert(s->material_hash, cap, h, s->n_materials);
    ++s->n_materials;
    return BO_OK;
}

bo_status scene_add_mesh(scene *s, scene_mesh *m, uint32_t *idx, bo_error *err) {
    if (!grow((void **)&s->meshes, s->n_meshes, &s->cap_meshes, sizeof *s->meshes)) {
        scene_mesh_free(m);
        return bo_error_set(err, BO_ERR_NOMEM, "scene: cannot add mesh %u", s->n_meshes);
    }
    *idx = s->n_meshes;
    s->meshes[s->n_meshes++] = *m;
    memset(m, 0, sizeof *m);
    return BO_OK;
}

bo_status scene_add_instance(scene *s, const scene_instance *inst, bo_error *err) {
    if (!grow((void **)&s->instances, s->n_instances, &s->cap_instances,
              sizeof *s->instances)) {
        return bo_error_set(err, BO_ERR_NOMEM, "scene: cannot add instance %u", s->n_instances);
    }
    s->instances[s->n_instances++] = *inst;
    return BO_OK;
}
