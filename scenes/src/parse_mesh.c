/* mesh { triangle / smooth_triangle ... }, and the rules it shares with mesh2.
 *
 * POV-Ray's rules (reference section 4): vertices and normals are stored as float;
 * triangles whose cross product is exactly zero are dropped, silently in POV-Ray (we
 * count them in one warning); normals are normalized and a zero one becomes <1,0,0>
 * with a warning; equal normals make a face flat; a mesh left without triangles is an
 * error. Inside a mesh, a triangle's texture can only be `texture { Name }`. */
#include "parse_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

bool scene__reserve(void **arr, size_t *cap, size_t need, size_t elem) {
    if (need <= *cap) {
        return true;
    }
    size_t ncap = *cap ? *cap : 64;
    while (ncap < need) {
        if (ncap > SIZE_MAX / 2 / elem) {
            return false;
        }
        ncap *= 2;
    }
    void *n = scene__realloc_large(*arr, *cap * elem, ncap * elem);
    if (!n) {
        return false;
    }
    *arr = n;
    *cap = ncap;
    return true;
}

bool scene__degenerate(const double p1[3], const double p2[3], const double p3[3]) {
    double a[3], b[3];
    for (int k = 0; k < 3; ++k) {
        a[k] = p1[k] - p2[k];
        b[k] = p3[k] - p2[k];
    }
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    return sqrt(x * x + y * y + z * z) == 0.0;
}

bool scene__normals_equal(const double n1[3], const double n2[3], const double n3[3]) {
    double l1 = 0.0, l2 = 0.0;
    for (int k = 0; k < 3; ++k) {
        l1 += (n1[k] - n2[k]) * (n1[k] - n2[k]);
        l2 += (n1[k] - n3[k]) * (n1[k] - n3[k]);
    }
    return !(fabs(l1) > PARSE_EPS || fabs(l2) > PARSE_EPS);
}

void scene__mesh_normal(parser *p, const token *t, double n[3], const char *kind,
                        bool *warned) {
    if (fabs(n[0]) < PARSE_EPS && fabs(n[1]) < PARSE_EPS && fabs(n[2]) < PARSE_EPS) {
        if (!*warned) {
            scene__warn_at(p, t->file, t->line, t->col,
                           "Normal vector in %s cannot be zero - changing it to <1,0,0>.",
                           kind);
            *warned = true;
        }
        n[0] = 1.0; /* only x: POV-Ray keeps the (tiny) other two, then normalizes */
    }
    double len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    if (!isfinite(len2)) {
        /* A component past ~1e154 overflows the square, and 1/sqrt(inf) would zero the
           normal; scaled by its largest component first it normalizes like any other.
           Only inputs that overflow take this path, so other normals keep their bits. */
        double m = fmax(fabs(n[0]), fmax(fabs(n[1]), fabs(n[2])));
        for (int k = 0; k < 3; ++k) {
            n[k] /= m;
        }
        len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    }
    double s = 1.0 / sqrt(len2);
    for (int k = 0; k < 3; ++k) {
        n[k] *= s;
    }
}

typedef struct mesh_build {
    float *pos, *nrm;
    size_t pos_cap, nrm_cap;
    uint32_t *mat;
    size_t mat_cap;
    uint8_t *flags;
    size_t flags_cap;
    uint32_t n_tris;
    uint32_t n_dropped;
    bool zero_normal_warned; /* POV-Ray says it once per mesh */
    bool any_smooth, any_material;
} mesh_build;

static void build_free(mesh_build *b) {
    free(b->pos);
    free(b->nrm);
    free(b->mat);
    free(b->flags);
}

/* texture { Name } inside a mesh triangle. */
static bo_status parse_triangle_texture(parser *p, uint32_t *mat) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    const symbol *s = p->tok.kind == TOK_IDENT
                          ? scene__symtab_find(&p->syms, p->tok.text, p->tok.len)
                          : NULL;
    if (!s || s->val.kind != SYM_TEXTURE) {
        return scene__expected(p, "a texture identifier (a mesh triangle takes only "
                                  "texture { Name })");
    }
    TRY(scene_add_material(p->sc, &s->val.mat, mat, p->err));
    TRY(scene__next(p));
    return scene__close_block(p, &kw);
}

static bool to_float3(const double *d, float *f) {
    for (int k = 0; k < 3; ++k) {
        if (!(fabs(d[k]) <= (double)FLT_MAX)) {
            return false;
        }
        f[k] = (float)d[k];
    }
    return true;
}

static bo_status parse_mesh_triangle(parser *p, mesh_build *b) {
    token kw = p->tok;
    bool smooth = scene__is_kw(p, KW_SMOOTH_TRIANGLE);
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    double pt[9], nr[9];
    /* sep: the vector before took the comma and the '<' after it (only where a comma may
     * follow: not after the last vector) */
    bool sep = false;
    for (int c = 0; c < 3; ++c) {
        bool comma;
        if (c > 0 && !sep) {
            TRY(scene__accept(p, TOK_COMMA, &comma));
        }
        token at = p->tok;
        double *pv = pt + 3 * (size_t)c, *nv = nr + 3 * (size_t)c;
        sep = false;
        if (smooth || c < 2) {
            TRY(scene__parse_vector3_entry(p, pv, &sep));
        } else {
            TRY(scene__parse_vector3(p, pv));
        }
        if (!(fabs(pv[0]) <= (double)FLT_MAX && fabs(pv[1]) <= (double)FLT_MAX &&
              fabs(pv[2]) <= (double)FLT_MAX)) {
            return scene__error_at(p, &at, BO_ERR_PARSE, "mesh vertex beyond float range");
        }
        if (smooth) {
            if (!sep) {
                TRY(scene__accept(p, TOK_COMMA, &comma));
            }
            token nt = p->tok;
            sep = false;
            if (c < 2) {
                TRY(scene__parse_vector3_entry(p, nv, &sep));
            } else {
                TRY(scene__parse_vector3(p, nv));
            }
            scene__mesh_normal(p, &nt, nv, "mesh", &b->zero_normal_warned);
        }
    }
    uint32_t mat = SCENE_MATERIAL_INHERIT;
    if (scene__is_kw(p, KW_TEXTURE)) {
        TRY(parse_triangle_texture(p, &mat));
    }
    TRY(scene__close_block(p, &kw));
    if (scene__degenerate(&pt[0], &pt[3], &pt[6])) {
        ++b->n_dropped;
        return BO_OK;
    }
    if (b->n_tris == UINT32_MAX / 3) {
        return scene__error_at(p, &kw, BO_ERR_LIMIT, "mesh has too many triangles");
    }
    size_t t = b->n_tris;
    /* Normals and materials are stored from the first face that has one on (the faces
     * before it get their placeholders then): a mesh of flat, untextured triangles
     * writes neither. */
    bool with_nrm = smooth || b->any_smooth;
    bool with_mat = mat != SCENE_MATERIAL_INHERIT || b->any_material;
    if (!scene__reserve((void **)&b->pos, &b->pos_cap, 9 * (t + 1), sizeof(float)) ||
        (with_nrm && !scene__reserve((void **)&b->nrm, &b->nrm_cap, 9 * (t + 1), sizeof(float))) ||
        (with_mat && !scene__reserve((void **)&b->mat, &b->mat_cap, t + 1, sizeof(uint32_t))) ||
        !scene__reserve((void **)&b->flags, &b->flags_cap, t + 1, 1)) {
        return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory (mesh of %zu triangles)", t);
    }
    for (int c = 0; c < 3; ++c) {
        (void)to_float3(&pt[3 * c], &b->pos[9 * t + 3 * (size_t)c]);
    }
    bool flat = !smooth || scene__normals_equal(&nr[0], &nr[3], &nr[6]);
    if (!smooth) {
        /* A flat face in a mesh that also has smooth ones: any unit normal will do, the
         * flag says the geometric one is used. */
        for (int k = 0; k < 9; ++k) {
            nr[k] = k % 3 == 0 ? 1.0 : 0.0;
        }
    }
    if (with_nrm && !b->any_smooth) {
        for (size_t k = 0; k < 9 * t; ++k) {
            b->nrm[k] = k % 3 == 0 ? 1.0f : 0.0f; /* the flat faces before this one */
        }
    }
    if (with_nrm) {
        for (size_t c = 0; c < 3; ++c) {
            (void)to_float3(&nr[3 * c], &b->nrm[9 * t + 3 * c]);
        }
    }
    if (with_mat && !b->any_material) {
        for (size_t i = 0; i < t; ++i) {
            b->mat[i] = SCENE_MATERIAL_INHERIT;
        }
    }
    if (with_mat) {
        b->mat[t] = mat;
    }
    b->any_smooth |= smooth;
    b->any_material |= mat != SCENE_MATERIAL_INHERIT;
    b->flags[t] = flat ? SCENE_TRI_FLAT : 0;
    ++b->n_tris;
    return BO_OK;
}

/* Moves the built arrays into a scene mesh. */
static bo_status build_finish(parser *p, mesh_build *b, uint32_t *mesh_idx) {
    scene_mesh m;
    memset(&m, 0, sizeof m);
    m.kind = SCENE_MESH_MESH;
    m.n_triangles = b->n_tris;
    m.n_vertices = 3 * b->n_tris;
    m.positions = b->pos;
    m.tri_flags = b->flags;
    b->pos = NULL;
    b->flags = NULL;
    m.indices = scene__alloc_large(sizeof(uint32_t) * m.n_vertices);
    if (b->any_smooth) {
        m.n_normals = m.n_vertices;
        m.normals = b->nrm;
        b->nrm = NULL;
        m.normal_indices = scene__alloc_large(sizeof(uint32_t) * m.n_vertices);
    }
    if (b->any_material) {
        m.materials = b->mat;
        b->mat = NULL;
    }
    if (!m.indices || (b->any_smooth && !m.normal_indices)) {
        scene_mesh_free(&m);
        return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
    }
    for (uint32_t i = 0; i < m.n_vertices; ++i) {
        m.indices[i] = i;
        if (m.normal_indices) {
            m.normal_indices[i] = i;
        }
    }
    return scene_add_mesh(p->sc, &m, mesh_idx, p->err);
}

bo_status scene__parse_mesh(parser *p, pobject *out) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    mesh_build b;
    memset(&b, 0, sizeof b);
    bo_status st = BO_OK;
    while (st == BO_OK && (scene__is_kw(p, KW_TRIANGLE) || scene__is_kw(p, KW_SMOOTH_TRIANGLE))) {
        st = parse_mesh_triangle(p, &b);
    }
    if (st == BO_OK && b.n_tris == 0) {
        st = scene__error_at(p, &kw, BO_ERR_PARSE, "No triangles in triangle mesh.");
    }
    uint32_t mesh_idx = 0;
    if (st == BO_OK) {
        if (b.n_dropped) {
            scene__warn_at(p, kw.file, kw.line, kw.col,
                           "mesh: %u degenerate triangle%s dropped (as POV-Ray does, silently)",
                           b.n_dropped, b.n_dropped == 1 ? "" : "s");
        }
        st = build_finish(p, &b, &mesh_idx);
    }
    build_free(&b);
    TRY(st);
    return scene__finish_mesh_object(p, out, &kw, mesh_idx);
}
