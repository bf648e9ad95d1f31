/* Colours, pigments, finishes and textures.
 *
 * Only uniform colours are read (rgb; filter and transmit are not), so transforms
 * written inside a texture, pigment or finish are read and have no effect, exactly as
 * in POV-Ray for a plain colour. A block starts from what it modifies: `pigment {}`
 * keeps the pigment it is written into, as POV-Ray's Parse_Pigment does. */
#include "parse_internal.h"

#include <string.h>

static const symbol *current_symbol(const parser *p) {
    return p->tok.kind == TOK_IDENT ? scene__symtab_find(&p->syms, p->tok.text, p->tok.len)
                                    : NULL;
}

bool scene__starts_colour(const parser *p) {
    if (p->tok.kind == TOK_KEYWORD) {
        switch ((kw_id)p->tok.id) {
            case KW_COLOR: case KW_COLOUR: case KW_RGB: case KW_RED: case KW_GREEN:
            case KW_BLUE: return true;
            default: return false;
        }
    }
    const symbol *s = current_symbol(p);
    return s && s->val.kind == SYM_COLOUR;
}

bo_status scene__parse_colour(parser *p, double out[3]) {
    if (scene__is_kw(p, KW_COLOR) || scene__is_kw(p, KW_COLOUR)) {
        TRY(scene__next(p));
    }
    token at = p->tok;
    if (scene__is_kw(p, KW_RGB)) {
        TRY(scene__next(p));
        TRY(scene__parse_vector3(p, out));
    } else if (scene__is_kw(p, KW_RED) || scene__is_kw(p, KW_GREEN) || scene__is_kw(p, KW_BLUE)) {
        out[0] = out[1] = out[2] = 0.0; /* modifiers below, on black */
    } else if (scene__starts_expr(p)) {
        pvalue v;
        TRY(scene__parse_value(p, &v));
        if (v.kind == VAL_FLOAT) {
            return scene__error_at(p, &at, BO_ERR_PARSE,
                                   "a float colour also sets filter and transmit in POV-Ray; "
                                   "write rgb %g",
                                   v.v[0]);
        }
        if (v.n < 3 || (v.n > 3 && (v.v[3] != 0.0 || (v.n > 4 && v.v[4] != 0.0)))) {
            return scene__error_at(p, &at, BO_ERR_PARSE,
                                   v.n < 3 ? "expected a colour, found a %u-component vector"
                                           : "unsupported colour with filter or transmit "
                                             "(%u components)",
                                   v.n);
        }
        memcpy(out, v.v, sizeof(double) * 3);
    } else {
        return scene__expected(p, "a colour (rgb <r, g, b>)");
    }
    for (;;) {
        int c = scene__is_kw(p, KW_RED) ? 0 : scene__is_kw(p, KW_GREEN) ? 1
                : scene__is_kw(p, KW_BLUE)                             ? 2
                                                                       : -1;
        if (c < 0) {
            return BO_OK;
        }
        TRY(scene__next(p));
        TRY(scene__parse_float(p, &out[c]));
    }
}

/* A transform inside a texture: read, checked, without effect on a uniform colour. */
static bo_status skip_transform(parser *p, bool *found) {
    mat4 t = mat4_identity();
    return scene__parse_transform(p, &t, found);
}

bo_status scene__parse_pigment(parser *p, double rgb[3]) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    const symbol *s = current_symbol(p);
    if (s && s->val.kind == SYM_PIGMENT) {
        memcpy(rgb, s->val.mat.pigment, sizeof(double) * 3);
        TRY(scene__next(p));
    } else if (scene__starts_colour(p) || (scene__starts_expr(p) && !s)) {
        TRY(scene__parse_colour(p, rgb));
    }
    for (;;) {
        bool found;
        TRY(skip_transform(p, &found));
        if (!found) {
            break;
        }
    }
    return scene__close_block(p, &kw);
}

static void finish_copy(scene_material *dst, const scene_material *src) {
    double pig[3];
    memcpy(pig, dst->pigment, sizeof pig);
    *dst = *src;
    memcpy(dst->pigment, pig, sizeof pig);
}

bo_status scene__parse_finish(parser *p, scene_material *m) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    const symbol *s = current_symbol(p);
    if (s && s->val.kind == SYM_FINISH) {
        finish_copy(m, &s->val.mat);
        TRY(scene__next(p));
    }
    for (;;) {
        if (p->tok.kind != TOK_KEYWORD) {
            break;
        }
        token item = p->tok;
        kw_id k = (kw_id)item.id;
        double *target = NULL;
        switch (k) {
            case KW_AMBIENT: {
                TRY(scene__next(p));
                if (scene__starts_colour(p)) {
                    TRY(scene__parse_colour(p, m->ambient));
                } else {
                    TRY(scene__parse_vector3(p, m->ambient));
                }
                continue;
            }
            case KW_DIFFUSE: target = &m->diffuse; break;
            case KW_BRILLIANCE: target = &m->brilliance; break;
            case KW_PHONG: target = &m->phong; break;
            case KW_PHONG_SIZE: target = &m->phong_size; break;
            case KW_SPECULAR: target = &m->specular; break;
            case KW_ROUGHNESS: {
                double r;
                TRY(scene__next(p));
                TRY(scene__parse_float(p, &r));
                if (r != 0.0) {
                    m->roughness_inv = 1.0 / r;
                } else {
                    m->roughness_inv = 0.0;
                    scene__warn_at(p, item.file, item.line, item.col, "Zero roughness used.");
                }
                continue;
            }
            default: break;
        }
        if (!target) {
            bool found;
            TRY(skip_transform(p, &found));
            if (found) {
                continue;
            }
            break;
        }
        TRY(scene__next(p));
        TRY(scene__parse_float(p, target));
    }
    return scene__close_block(p, &kw);
}

bo_status scene__parse_texture(parser *p, scene_material *m) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    const symbol *s = current_symbol(p);
    if (s && s->val.kind == SYM_TEXTURE) {
        *m = s->val.mat;
        TRY(scene__next(p));
    }
    for (;;) {
        if (scene__is_kw(p, KW_PIGMENT)) {
            TRY(scene__parse_pigment(p, m->pigment));
        } else if (scene__is_kw(p, KW_FINISH)) {
            TRY(scene__parse_finish(p, m));
        } else {
            bool found;
            TRY(skip_transform(p, &found));
            if (!found) {
                break;
            }
        }
    }
    return scene__close_block(p, &kw);
}
