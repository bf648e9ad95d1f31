/* mesh2 { vertex_vectors normal_vectors uv_vectors texture_list face_indices
 *         normal_indices uv_indices, object modifiers }
 *
 * The sections come in that order (POV-Ray's); vertex_vectors and face_indices are
 * required. Each section starts with its count, which must match the entries that
 * follow exactly. Commas between entries are optional, as in POV-Ray. Without
 * normal_indices the face indices are reused for normals, which needs as many normals as
 * vertices. uv data is read and dropped. Faces whose cross product is exactly zero are
 * kept but never hit (SCENE_TRI_DEGENERATE); a face whose three normals are equal is
 * flat. This is the hot path for big scenes: no allocation per entry, and a plain
 * <x, y, z> entry followed by ',' and the next '<' is read in one go by the lexer
 * (scene__parse_vector3_entry); anything else goes through the expression parser. */
#include "parse_internal.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Preallocate at most this many entries from a count the input claims. */
#define RESERVE_HINT_MAX (1u << 20)

typedef struct section {
    token kw;       /* the section keyword */
    token count_at; /* its count */
    uint32_t count;
} section;

typedef struct mesh2_build {
    float *pos, *nrm;
    size_t pos_cap, nrm_cap;
    uint32_t n_pos, n_nrm;
    uint32_t *idx, *nidx, *mat;
    size_t idx_cap, nidx_cap, mat_cap;
    uint32_t n_faces, n_nidx;
    bool any_material;
    uint32_t *textures; /* texture_list: scene material indices */
    size_t textures_cap;
    uint32_t n_textures;
    token normals_kw;
} mesh2_build;

static void build_free(mesh2_build *b) {
    free(b->pos);
    free(b->nrm);
    free(b->idx);
    free(b->nidx);
    free(b->mat);
    free(b->textures);
}

static bo_status nomem(parser *p) {
    return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory (mesh2)");
}

/* "keyword { count," : opens the block and reads the count. */
static bo_status section_begin(parser *p, section *s) {
    s->kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &s->kw));
    s->count_at = p->tok;
    double c;
    TRY(scene__parse_float(p, &c));
    if (!(c >= 0.0 && c < (double)UINT32_MAX) || c != floor(c)) {
        return scene__error_at(p, &s->count_at, BO_ERR_PARSE,
                               "%.*s: the count must be a non-negative integer below 2^32-1, "
                               "found %g",
                               (int)s->kw.len, s->kw.text, c);
    }
    s->count = (uint32_t)c;
    bool comma;
    return scene__accept(p, TOK_COMMA, &comma);
}

/* Before entry i: '}' too early is a count mismatch. */
static bo_status section_entry(parser *p, const section *s, uint32_t i) {
    if (p->tok.kind == TOK_RBRACE) {
        return scene__error_at(p, &p->tok, BO_ERR_PARSE,
                               "%.*s: the count at %u:%u says %u, found %u entr%s", (int)s->kw.len,
                               s->kw.text, s->count_at.line, s->count_at.col, s->count, i,
                               i == 1 ? "y" : "ies");
    }
    return BO_OK;
}

static bo_status section_end(parser *p, const section *s) {
    if (p->tok.kind != TOK_RBRACE && p->tok.kind != TOK_EOF) {
        char found[96];
        return scene__error_at(p, &p->tok, BO_ERR_PARSE,
                               "%.*s: the count at %u:%u says %u, but more entries follow "
                               "(expected '}', found %s)",
                               (int)s->kw.len, s->kw.text, s->count_at.line, s->count_at.col,
                               s->count, scene__describe(p, &p->tok, found, sizeof found));
    }
    return scene__close_block(p, &s->kw);
}

static bo_status parse_vectors(parser *p, bool normals, float **arr, size_t *cap,
                               uint32_t *n_out) {
    section s;
    TRY(section_begin(p, &s));
    size_t hint = s.count < RESERVE_HINT_MAX ? s.count : RESERVE_HINT_MAX;
    bool zero_warned = false; /* POV-Ray says it once per mesh2 */
    if (!scene__reserve((void **)arr, cap, 3 * hint + 3, sizeof(float))) {
        return nomem(p);
    }
    for (uint32_t i = 0; i < s.count; ++i) {
        TRY(section_entry(p, &s, i));
        token at = p->tok;
        double v[3];
        bool sep;
        TRY(scene__parse_vector3_entry(p, v, &sep));
        if (normals) {
            scene__mesh_normal(p, &at, v, "mesh2", &zero_warned);
        } else if (!(fabs(v[0]) <= (double)FLT_MAX && fabs(v[1]) <= (double)FLT_MAX && fabs(v[2]) <= (double)FLT_MAX)) {
            return scene__error_at(p, &at, BO_ERR_PARSE,
                                   "vertex %u is beyond float range (mesh2 stores floats)", i);
        }
        if (!scene__reserve((void **)arr, cap, 3 * (size_t)i + 3, sizeof(float))) {
            return nomem(p);
        }
        float *f = *arr + 3 * (size_t)i;
        f[0] = (float)v[0];
        f[1] = (float)v[1];
        f[2] = (float)v[2];
        bool comma;
        if (!sep) {
            TRY(scene__accept(p, TOK_COMMA, &comma));
        }
    }
    *n_out = s.count;
    return section_end(p, &s);
}

/* uv_vectors / uv_indices: read for syntax, dropped. */
static bo_status skip_values(parser *p) {
    section s;
    TRY(section_begin(p, &s));
    for (uint32_t i = 0; i < s.count; ++i) {
        TRY(section_entry(p, &s, i));
        pvalue v;
        TRY(scene__parse_value(p, &v));
        bool comma;
        TRY(scene__accept(p, TOK_COMMA, &comma));
    }
    return section_end(p, &s);
}

static bo_status parse_texture_list(parser *p, mesh2_build *b) {
    section s;
    TRY(section_begin(p, &s));
    for (uint32_t i = 0; i < s.count; ++i) {
        TRY(section_entry(p, &s, i));
        if (!scene__is_kw(p, KW_TEXTURE)) {
            return scene__expected(p, "texture { ... } in texture_list");
        }
        if (!scene__reserve((void **)&b->textures, &b->textures_cap, (size_t)i + 1,
                            sizeof(uint32_t))) {
            return nomem(p);
        }
        scene_material m;
        scene_material_defaults(&m);
        TRY(scene__parse_texture(p, &m));
        TRY(scene_add_material(p->sc, &m, &b->textures[i], p->err));
        bool comma;
        TRY(scene__accept(p, TOK_COMMA, &comma));
    }
    b->n_textures = s.count;
    return section_end(p, &s);
}

/* One <a, b, c> of indices into a table of n entries, then the optional comma. */
static bo_status parse_index3(parser *p, uint32_t n, const char *what, const char *whats,
                             uint32_t out[3]) {
    token at = p->tok;
    double v[3];
    bool sep;
    TRY(scene__parse_vector3_entry(p, v, &sep));
    for (int k = 0; k < 3; ++k) {
        if (!(v[k] >= 0.0 && v[k] < (double)n)) { /* also catches NaN */
            return scene__error_at(p, &at, BO_ERR_PARSE,
                                   "Mesh %s index out of range: %g (the mesh2 has %u %s)", what,
                                   v[k], n, n == 1 ? what : whats);
        }
        out[k] = (uint32_t)v[k]; /* POV-Ray truncates */
    }
    bool comma;
    return sep ? BO_OK : scene__accept(p, TOK_COMMA, &comma);
}

/* Optional texture index (or three) after a face, when there is a texture_list. */
static bo_status parse_face_texture(parser *p, const mesh2_build *b, uint32_t *mat) {
    *mat = SCENE_MATERIAL_INHERIT;
    if (b->n_textures == 0 || p->tok.kind == TOK_LT || p->tok.kind == TOK_RBRACE ||
        !scene__starts_expr(p)) {
        return BO_OK;
    }
    token at = p->tok;
    double t[3];
    int n = 0;
    for (; n < 3; ++n) {
        if (n > 0) {
            bool comma;
            TRY(scene__accept(p, TOK_COMMA, &comma));
            if (n == 1 && (p->tok.kind == TOK_LT || p->tok.kind == TOK_RBRACE ||
                           !scene__starts_expr(p))) {
                break;
            }
        }
        TRY(scene__parse_float(p, &t[n]));
        if (!(t[n] >= 0.0 && t[n] < (double)b->n_textures)) {
            return scene__error_at(p, &at, BO_ERR_PARSE,
                                   "texture index out of range: %g (the texture_list has %u)",
                                   t[n], b->n_textures);
        }
    }
    if (n == 3 && ((uint32_t)t[0] != (uint32_t)t[1] || (uint32_t)t[0] != (uint32_t)t[2])) {
        return scene__error_at(p, &at, BO_ERR_PARSE,
                               "unsupported: three different texture indices (interpolated "
                               "textures)");
    }
    *mat = b->textures[(uint32_t)t[0]];
    return BO_OK;
}

static bo_status parse_faces(parser *p, mesh2_build *b) {
    section s;
    TRY(section_begin(p, &s));
    size_t hint = s.count < RESERVE_HINT_MAX ? s.count : RESERVE_HINT_MAX;
    if (!scene__reserve((void **)&b->idx, &b->idx_cap, 3 * hint + 3, sizeof(uint32_t))) {
        return nomem(p);
    }
    for (uint32_t i = 0; i < s.count; ++i) {
        TRY(section_entry(p, &s, i));
        if (!scene__reserve((void **)&b->idx, &b->idx_cap, 3 * (size_t)i + 3, sizeof(uint32_t)) ||
            (b->n_textures &&
             !scene__reserve((void **)&b->mat, &b->mat_cap, (size_t)i + 1, sizeof(uint32_t)))) {
            return nomem(p);
        }
        TRY(parse_index3(p, b->n_pos, "vertex", "vertices", b->idx + 3 * (size_t)i));
        if (b->n_textures) {
            bool comma;
            TRY(parse_face_texture(p, b, &b->mat[i]));
            b->any_material |= b->mat[i] != SCENE_MATERIAL_INHERIT;
            TRY(scene__accept(p, TOK_COMMA, &comma));
        }
    }
    b->n_faces = s.count;
    TRY(section_end(p, &s));
    if (b->n_faces == 0) {
        return scene__error_at(p, &s.kw, BO_ERR_PARSE, "No triangles in triangle mesh.");
    }
    return BO_OK;
}

static bo_status parse_normal_indices(parser *p, mesh2_build *b) {
    section s;
    token kw = p->tok;
    if (b->n_nrm == 0) {
        return scene__error_at(p, &kw, BO_ERR_PARSE, "normal_indices without normal_vectors");
    }
    TRY(section_begin(p, &s));
    if (s.count != b->n_faces) {
        return scene__error_at(p, &s.count_at, BO_ERR_PARSE,
                               "normal_indices: %u entries for %u faces (face_indices)", s.count,
                               b->n_faces);
    }
    if (!scene__reserve((void **)&b->nidx, &b->nidx_cap, 3 * (size_t)s.count + 3,
                        sizeof(uint32_t))) {
        return nomem(p);
    }
    for (uint32_t i = 0; i < s.count; ++i) {
        TRY(section_entry(p, &s, i));
        TRY(parse_index3(p, b->n_nrm, "normal", "normals", b->nidx + 3 * (size_t)i));
    }
    b->n_nidx = s.count;
    return section_end(p, &s);
}

static bool face_degenerate(const float *pos, const uint32_t *ix) {
    double p[9];
    for (int c = 0; c < 3; ++c) {
        for (int k = 0; k < 3; ++k) {
            p[3 * c + k] = (double)pos[3 * (size_t)ix[c] + (size_t)k];
        }
    }
    return scene__degenerate(&p[0], &p[3], &p[6]);
}

static bool face_flat(const float *nrm, const uint32_t *nx) {
    double n[9];
    for (int c = 0; c < 3; ++c) {
        for (int k = 0; k < 3; ++k) {
            n[3 * c + k] = (double)nrm[3 * (size_t)nx[c] + (size_t)k];
        }
    }
    return scene__normals_equal(&n[0], &n[3], &n[6]);
}

/* Flags per face, normal indices by default, and the hand-over to a scene mesh. */
static bo_status build_finish(parser *p, mesh2_build *b, const token *kw, uint32_t *mesh_idx) {
    if (b->n_nrm && !b->nidx) {
        if (b->n_nrm != b->n_pos) {
            return scene__error_at(p, &b->normals_kw, BO_ERR_PARSE,
                                   "normal_vectors: %u normals for %u vertices and no "
                                   "normal_indices (they must then match)",
                                   b->n_nrm, b->n_pos);
        }
        b->nidx = scene__alloc_large(sizeof(uint32_t) * 3 * (size_t)b->n_faces);
        if (!b->nidx) {
            return nomem(p);
        }
        memcpy(b->nidx, b->idx, sizeof(uint32_t) * 3 * (size_t)b->n_faces);
    }
    scene_mesh m;
    memset(&m, 0, sizeof m);
    m.kind = SCENE_MESH_MESH2;
    m.tri_flags = malloc(b->n_faces);
    if (!m.tri_flags) {
        return nomem(p);
    }
    uint32_t n_degenerate = 0;
    for (uint32_t f = 0; f < b->n_faces; ++f) {
        uint8_t fl = 0;
        if (face_degenerate(b->pos, b->idx + 3 * (size_t)f)) {
            fl |= SCENE_TRI_DEGENERATE;
            ++n_degenerate;
        }
        if (!b->nidx || face_flat(b->nrm, b->nidx + 3 * (size_t)f)) {
            fl |= SCENE_TRI_FLAT;
        }
        m.tri_flags[f] = fl;
    }
    if (n_degenerate) {
        scene__warn_at(p, kw->file, kw->line, kw->col,
                       "mesh2: %u degenerate face%s kept, never hit (POV-Ray does not warn)",
                       n_degenerate, n_degenerate == 1 ? "" : "s");
    }
    m.n_vertices = b->n_pos;
    m.n_triangles = b->n_faces;
    m.n_normals = b->n_nrm;
    m.positions = b->pos;
    m.indices = b->idx;
    m.normals = b->n_nrm ? b->nrm : NULL;
    m.normal_indices = b->n_nrm ? b->nidx : NULL;
    m.materials = b->any_material ? b->mat : NULL;
    b->pos = NULL;
    b->idx = NULL;
    if (b->n_nrm) {
        b->nrm = NULL;
        b->nidx = NULL;
    }
    if (b->any_material) {
        b->mat = NULL;
    }
    return scene_add_mesh(p->sc, &m, mesh_idx, p->err);
}

static const char *const section_order =
    "vertex_vectors, normal_vectors, uv_vectors, texture_list, face_indices, normal_indices, "
    "uv_indices";

static bo_status parse_body(parser *p, mesh2_build *b, const token *kw, uint32_t *mesh_idx) {
    if (!scene__is_kw(p, KW_VERTEX_VECTORS)) {
        char what[160];
        snprintf(what, sizeof what, "vertex_vectors (mesh2 sections come in the order %s)",
                 section_order);
        return scene__expected(p, what);
    }
    TRY(parse_vectors(p, false, &b->pos, &b->pos_cap, &b->n_pos));
    if (scene__is_kw(p, KW_NORMAL_VECTORS)) {
        b->normals_kw = p->tok;
        TRY(parse_vectors(p, true, &b->nrm, &b->nrm_cap, &b->n_nrm));
    }
    if (scene__is_kw(p, KW_UV_VECTORS)) {
        TRY(skip_values(p));
    }
    if (scene__is_kw(p, KW_TEXTURE_LIST)) {
        TRY(parse_texture_list(p, b));
    }
    if (!scene__is_kw(p, KW_FACE_INDICES)) {
        char what[160];
        snprintf(what, sizeof what, "face_indices (mesh2 sections come in the order %s)",
                 section_order);
        return scene__expected(p, what);
    }
    TRY(parse_faces(p, b));
    if (scene__is_kw(p, KW_NORMAL_INDICES)) {
        TRY(parse_normal_indices(p, b));
    }
    if (scene__is_kw(p, KW_UV_INDICES)) {
        TRY(skip_values(p));
    }
    return build_finish(p, b, kw, mesh_idx);
}

bo_status scene__parse_mesh2(parser *p, pobject *out) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    mesh2_build b;
    memset(&b, 0, sizeof b);
    uint32_t mesh_idx = 0;
    bo_status st = parse_body(p, &b, &kw, &mesh_idx);
    build_free(&b);
    TRY(st);
    return scene__finish_mesh_object(p, out, &kw, mesh_idx);
}
