/* Objects: triangle, smooth_triangle, the object modifiers, and the placement of a
 * finished object into the scene. (mesh and mesh2 bodies are in parse_mesh*.c; union and
 * object { } nesting in parse_union.c.)
 *
 * An object under construction is a flat list of leaves (pobject): a union only passes
 * its transforms, texture and no_shadow on to its children (POV-Ray, section 4), so
 * nested unions need no tree. A union's own texture is kept apart until the union can no
 * longer change (it is nested in another one, or placed), then given to the leaves that
 * have none, which is POV-Ray's inheritance order. */
#include "parse_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void scene__pobject_free(pobject *o) {
    free(o->leaves);
    memset(o, 0, sizeof *o);
}

bo_status scene__pobject_add_leaf(pobject *o, const leaf *l, bo_error *err) {
    if (o->n == o->cap) {
        uint32_t cap = o->cap ? o->cap * 2 : 4;
        leaf *nl = cap > o->cap ? realloc(o->leaves, sizeof *nl * cap) : NULL;
        if (!nl) {
            return bo_error_set(err, BO_ERR_NOMEM, "out of memory (object with %u parts)", o->n);
        }
        o->leaves = nl;
        o->cap = cap;
    }
    o->leaves[o->n++] = *l;
    return BO_OK;
}

bo_status scene__pobject_copy(const pobject *src, pobject *dst, bo_error *err) {
    *dst = *src;
    dst->leaves = NULL;
    dst->n = dst->cap = 0;
    if (src->n == 0) {
        return BO_OK;
    }
    dst->leaves = malloc(sizeof *dst->leaves * src->n);
    if (!dst->leaves) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory (object with %u parts)", src->n);
    }
    memcpy(dst->leaves, src->leaves, sizeof *dst->leaves * src->n);
    dst->n = dst->cap = src->n;
    return BO_OK;
}

void scene__inherit_texture(pobject *o) {
    if (!o->is_union || !o->has_texture) {
        return;
    }
    for (uint32_t i = 0; i < o->n; ++i) {
        if (!o->leaves[i].has_texture) {
            o->leaves[i].has_texture = true;
            o->leaves[i].tex = o->tex;
        }
    }
    o->has_texture = false;
}

bool scene__starts_object(const parser *p) {
    if (p->tok.kind != TOK_KEYWORD) {
        return false;
    }
    switch ((kw_id)p->tok.id) {
        case KW_MESH: case KW_MESH2: case KW_TRIANGLE: case KW_SMOOTH_TRIANGLE: case KW_UNION:
        case KW_OBJECT: return true;
        default: return false;
    }
}

/* ---- transforms ------------------------------------------------------------------------ */

static bo_status parse_matrix(parser *p, mat4 *t) {
    double v[12];
    TRY(scene__expect(p, TOK_LT, "'<' after matrix"));
    for (int i = 0; i < 12; ++i) {
        TRY(scene__parse_float(p, &v[i]));
        if (i < 11) {
            TRY(scene__expect(p, TOK_COMMA, "',' between the 12 matrix values"));
        }
    }
    TRY(scene__expect(p, TOK_GT, "'>' after the 12 matrix values"));
    *t = mat4_from_pov(v);
    return BO_OK;
}

bo_status scene__parse_transform(parser *p, mat4 *t, bool *found) {
    *found = false;
    if (p->tok.kind != TOK_KEYWORD) {
        return BO_OK;
    }
    token kw = p->tok;
    double v[3];
    switch ((kw_id)kw.id) {
        case KW_TRANSLATE:
            TRY(scene__next(p));
            TRY(scene__parse_vector3(p, v));
            *t = mat4_translate(v);
            break;
        case KW_ROTATE:
            TRY(scene__next(p));
            TRY(scene__parse_vector3(p, v));
            *t = mat4_rotate(v);
            break;
        case KW_SCALE:
            TRY(scene__next(p));
            TRY(scene__parse_vector3(p, v));
            for (int k = 0; k < 3; ++k) {
                if (fabs(v[k]) < PARSE_EPS) { /* POV-Ray's Parse_Scale rule */
                    scene__warn_at(p, kw.file, kw.line, kw.col,
                                   "Illegal Value: Scale %c by 0.0. Changed to 1.0.", "XYZ"[k]);
                    v[k] = 1.0;
                }
            }
            *t = mat4_scale(v);
            break;
        case KW_MATRIX: {
            TRY(scene__next(p));
            TRY(parse_matrix(p, t));
            mat4 inv;
            if (!mat4_invert(t, &inv)) {
                return scene__error_at(p, &kw, BO_ERR_PARSE, "singular matrix (no inverse)");
            }
            break;
        }
        default: return BO_OK;
    }
    *found = true;
    return BO_OK;
}

static void normalize3(double n[3]) {
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (l > 0.0) {
        double s = 1.0 / l;
        for (int k = 0; k < 3; ++k) {
            n[k] *= s;
        }
    }
}

/* A smooth triangle's normals go through the inverse transpose; only a scale renormalizes
 * them: POV-Ray's rotate and matrix use MTransNormal alone (povray-rules.md rule 3.2.6),
 * so after a shearing matrix the interpolated normals are of non-unit ones. */
static bo_status apply_transform(parser *p, const token *at, pobject *o, const mat4 *t,
                                 bool renormalize) {
    mat4 inv;
    if (!mat4_invert(t, &inv)) {
        return scene__error_at(p, at, BO_ERR_PARSE, "transform has no inverse");
    }
    for (uint32_t i = 0; i < o->n; ++i) {
        leaf *l = &o->leaves[i];
        if (l->kind == LEAF_MESH) {
            l->m = mat4_mul(&l->m, t);
            continue;
        }
        for (int c = 0; c < 3; ++c) {
            mat4_apply_point(t, &l->p[3 * c], &l->p[3 * c]);
            if (l->kind == LEAF_SMOOTH_TRIANGLE) {
                mat4_apply_normal(&inv, &l->n[3 * c], &l->n[3 * c]);
                if (renormalize) {
                    normalize3(&l->n[3 * c]);
                }
            }
        }
    }
    return BO_OK;
}

/* ---- modifiers --------------------------------------------------------------------------- */

static scene_material *texture_slot(pobject *o, bool **has) {
    if (o->is_union || o->n != 1) {
        *has = &o->has_texture;
        return &o->tex;
    }
    *has = &o->leaves[0].has_texture;
    return &o->leaves[0].tex;
}

bo_status scene__finish_mesh_object(parser *p, pobject *out, const token *kw, uint32_t mesh_idx) {
    leaf l;
    memset(&l, 0, sizeof l);
    l.kind = LEAF_MESH;
    l.mesh_idx = mesh_idx;
    l.m = mat4_identity();
    l.file = kw->file;
    l.line = kw->line;
    l.col = kw->col;
    out->is_union = false;
    TRY(scene__pobject_add_leaf(out, &l, p->err));
    TRY(scene__parse_object_mods(p, out));
    return scene__close_block(p, kw);
}

bo_status scene__parse_object_mods(parser *p, pobject *o) {
    for (;;) {
        token at = p->tok;
        bool *has;
        scene_material *slot = texture_slot(o, &has);
        if (scene__is_kw(p, KW_TEXTURE)) {
            /* A new texture starts from the default one; over an existing texture POV-Ray
             * layers it on top, and with opaque pigments only the top layer shows. */
            scene_material m;
            scene_material_defaults(&m);
            TRY(scene__parse_texture(p, &m));
            *slot = m;
            *has = true;
        } else if (scene__is_kw(p, KW_PIGMENT) || scene__is_kw(p, KW_FINISH)) {
            if (!*has) {
                scene_material_defaults(slot);
                *has = true;
            }
            if (scene__is_kw(p, KW_PIGMENT)) {
                TRY(scene__parse_pigment(p, slot->pigment));
            } else {
                TRY(scene__parse_finish(p, slot));
            }
        } else if (scene__is_kw(p, KW_NO_SHADOW)) {
            for (uint32_t i = 0; i < o->n; ++i) {
                o->leaves[i].no_shadow = true;
            }
            TRY(scene__next(p));
        } else {
            mat4 t;
            bool found;
            bool is_scale = p->tok.kind == TOK_KEYWORD && p->tok.id == KW_SCALE;
            TRY(scene__parse_transform(p, &t, &found));
            if (!found) {
                return BO_OK;
            }
            TRY(apply_transform(p, &at, o, &t, is_scale));
        }
    }
}

/* ---- triangle, smooth_triangle ----------------------------------------------------------- */

/* POV-Ray's Compute_Smooth_Triangle test: the vertex normals must lie strictly on one
 * side of the plane, else the triangle is degenerate. */
static bool normals_one_side(const double *pts, const double *nrm) {
    double a[3], b[3], n[3];
    for (int k = 0; k < 3; ++k) {
        a[k] = pts[k] - pts[3 + k];
        b[k] = pts[6 + k] - pts[3 + k];
    }
    n[0] = a[1] * b[2] - a[2] * b[1];
    n[1] = a[2] * b[0] - a[0] * b[2];
    n[2] = a[0] * b[1] - a[1] * b[0];
    int pos = 0, neg = 0;
    for (int c = 0; c < 3; ++c) {
        double d = n[0] * nrm[3 * c] + n[1] * nrm[3 * c + 1] + n[2] * nrm[3 * c + 2];
        pos += d > 0.0;
        neg += d < 0.0;
    }
    return pos == 3 || neg == 3;
}

static bool leaf_degenerate(const leaf *l) {
    if (scene__degenerate(&l->p[0], &l->p[3], &l->p[6])) {
        return true;
    }
    return l->kind == LEAF_SMOOTH_TRIANGLE && (l->zero_normal || !normals_one_side(l->p, l->n));
}

bo_status scene__parse_triangle(parser *p, pobject *out) {
    token kw = p->tok;
    bool smooth = scene__is_kw(p, KW_SMOOTH_TRIANGLE);
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    leaf l;
    memset(&l, 0, sizeof l);
    l.kind = smooth ? LEAF_SMOOTH_TRIANGLE : LEAF_TRIANGLE;
    l.file = kw.file;
    l.line = kw.line;
    l.col = kw.col;
    for (int c = 0; c < 3; ++c) {
        bool comma;
        if (c > 0) {
            TRY(scene__accept(p, TOK_COMMA, &comma));
        }
        TRY(scene__parse_vector3(p, &l.p[3 * c]));
        if (smooth) {
            TRY(scene__accept(p, TOK_COMMA, &comma));
            double *n = &l.n[3 * c];
            TRY(scene__parse_vector3(p, n));
            if (n[0] == 0.0 && n[1] == 0.0 && n[2] == 0.0) {
                l.zero_normal = true;
            }
            normalize3(n);
        }
    }
    /* Judged as written, before the modifiers: POV-Ray tests it right after the corners. */
    bool degenerate = leaf_degenerate(&l);
    if (degenerate) {
        scene__warn_at(p, kw.file, kw.line, kw.col, "Degenerate triangle. Please remove.");
    }
    out->is_union = false;
    TRY(scene__pobject_add_leaf(out, &l, p->err));
    TRY(scene__parse_object_mods(p, out));
    TRY(scene__close_block(p, &kw));
    if (degenerate) {
        /* POV-Ray drops it (reference section 4): read to its end, then forgotten. A
         * union still counts it as a child, as POV-Ray's CSG parser does. */
        --out->n;
    }
    return BO_OK;
}

/* ---- placement ---------------------------------------------------------------------------- */

static bo_status plain_mesh(parser *p, const leaf *l, uint32_t *mesh_idx) {
    scene_mesh m;
    memset(&m, 0, sizeof m);
    bool smooth = l->kind == LEAF_SMOOTH_TRIANGLE;
    m.kind = smooth ? SCENE_MESH_SMOOTH_TRIANGLE : SCENE_MESH_TRIANGLE;
    m.n_vertices = 3;
    m.n_triangles = 1;
    m.positions = malloc(sizeof(float) * 9);
    m.positions_f64 = malloc(sizeof(double) * 9);
    m.indices = malloc(sizeof(uint32_t) * 3);
    m.tri_flags = malloc(1);
    if (smooth) {
        m.n_normals = 3;
        m.normals = malloc(sizeof(float) * 9);
        m.normals_f64 = malloc(sizeof(double) * 9);
        m.normal_indices = malloc(sizeof(uint32_t) * 3);
    }
    if (!m.positions || !m.positions_f64 || !m.indices || !m.tri_flags ||
        (smooth && (!m.normals || !m.normals_f64 || !m.normal_indices))) {
        scene_mesh_free(&m);
        return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
    }
    for (int k = 0; k < 9; ++k) {
        if (!(fabs(l->p[k]) <= (double)FLT_MAX)) {
            scene_mesh_free(&m);
            token at = {.file = l->file, .line = l->line, .col = l->col};
            return scene__error_at(p, &at, BO_ERR_PARSE,
                                   "triangle corner beyond float range (%g)", l->p[k]);
        }
        m.positions_f64[k] = l->p[k];
        m.positions[k] = (float)l->p[k];
        if (smooth) {
            m.normals_f64[k] = l->n[k];
            m.normals[k] = (float)l->n[k];
        }
    }
    for (uint32_t k = 0; k < 3; ++k) {
        m.indices[k] = k;
        if (smooth) {
            m.normal_indices[k] = k;
        }
    }
    /* Degenerate as written means dropped at parse time (zero normals included); this
     * flags one that only its transform made degenerate, which POV-Ray keeps and never
     * hits. */
    m.tri_flags[0] = (uint8_t)((smooth ? 0 : SCENE_TRI_FLAT) |
                               (leaf_degenerate(l) ? SCENE_TRI_DEGENERATE : 0));
    return scene_add_mesh(p->sc, &m, mesh_idx, p->err);
}

bo_status scene__place_object(parser *p, pobject *o) {
    scene__inherit_texture(o);
    if (o->n == 0) {
        return BO_OK;
    }
    scene *s = p->sc;
    uint32_t obj = s->n_objects++;
    for (uint32_t i = 0; i < o->n; ++i) {
        const leaf *l = &o->leaves[i];
        scene_material def;
        scene_material_defaults(&def);
        scene_instance in;
        memset(&in, 0, sizeof in);
        TRY(scene_add_material(s, l->has_texture ? &l->tex : &def, &in.material_idx, p->err));
        in.object_idx = obj;
        in.no_shadow = l->no_shadow;
        if (l->kind == LEAF_MESH) {
            in.mesh_idx = l->mesh_idx;
            in.transform = l->m;
        } else {
            TRY(plain_mesh(p, l, &in.mesh_idx));
            in.transform = mat4_identity();
        }
        TRY(scene_add_instance(s, &in, p->err));
    }
    return BO_OK;
}
