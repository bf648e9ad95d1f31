/* #version, #declare and #local. (#include is entered in parser.c's token stream.)
 *
 * A directive may stand anywhere, as in POV-Ray: the token stream calls in here when it
 * meets one. While a directive is read, p->in_directive leaves a following directive as
 * the current token instead of recursing, so directives never nest. */
#include "parse_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static bo_status parse_version(parser *p, const token *dir) {
    double v;
    token at = p->tok;
    TRY(scene__parse_float(p, &v));
    if (v < 3.5) {
        return scene__error_at(p, &at, BO_ERR_PARSE,
                               "unsupported #version %g: the camera and gamma rules read here "
                               "are those of 3.5 and later",
                               v);
    }
    if (p->n_statements > 0) {
        scene__warn_at(p, dir->file, dir->line, dir->col,
                       "#version should be the first statement of the scene");
    }
    if (v > 3.7) {
        scene__warn_at(p, dir->file, dir->line, dir->col,
                       "#version %g is newer than 3.7, the version whose rules are followed", v);
    }
    p->sc->version = v;
    p->sc->has_version = true;
    return BO_OK;
}

/* The value after '=': a texture, pigment, finish, object, colour or numeric expression,
 * or a copy of another identifier's value. */
static bo_status parse_rvalue(parser *p, sym_value *v) {
    memset(v, 0, sizeof *v);
    scene_material_defaults(&v->mat);
    if (scene__is_kw(p, KW_TEXTURE)) {
        v->kind = SYM_TEXTURE;
        return scene__parse_texture(p, &v->mat);
    }
    if (scene__is_kw(p, KW_PIGMENT)) {
        v->kind = SYM_PIGMENT;
        return scene__parse_pigment(p, v->mat.pigment);
    }
    if (scene__is_kw(p, KW_FINISH)) {
        v->kind = SYM_FINISH;
        return scene__parse_finish(p, &v->mat);
    }
    if (scene__starts_object(p)) {
        v->kind = SYM_OBJECT;
        v->obj = calloc(1, sizeof *v->obj);
        if (!v->obj) {
            return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
        }
        return scene__parse_object(p, v->obj);
    }
    if (p->tok.kind == TOK_IDENT) {
        const symbol *s = scene__symtab_find(&p->syms, p->tok.text, p->tok.len);
        if (s && s->val.kind != SYM_FLOAT && s->val.kind != SYM_VECTOR &&
            s->val.kind != SYM_COLOUR) {
            *v = s->val;
            v->obj = NULL;
            if (s->val.kind == SYM_OBJECT) {
                v->obj = calloc(1, sizeof *v->obj);
                if (!v->obj) {
                    return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
                }
                TRY(scene__pobject_copy(s->val.obj, v->obj, p->err));
            }
            return scene__next(p);
        }
    }
    if (scene__starts_colour(p)) {
        v->kind = SYM_COLOUR;
        v->num.kind = VAL_COLOUR;
        v->num.n = 3;
        return scene__parse_colour(p, v->num.v);
    }
    if (scene__starts_expr(p)) {
        TRY(scene__parse_value(p, &v->num));
        v->kind = v->num.kind == VAL_FLOAT    ? SYM_FLOAT
                  : v->num.kind == VAL_COLOUR ? SYM_COLOUR
                                              : SYM_VECTOR;
        return BO_OK;
    }
    return scene__expected(p, "a value after '=' (float, vector, colour, pigment, finish, "
                              "texture or object)");
}

static bo_status parse_declare(parser *p, const token *dir) {
    if (p->tok.kind != TOK_IDENT) {
        char what[48];
        snprintf(what, sizeof what, "an identifier after #%.*s", (int)dir->len, dir->text);
        return scene__expected(p, what);
    }
    token name = p->tok;
    TRY(scene__next(p));
    TRY(scene__expect(p, TOK_EQUALS, "'=' after the identifier"));
    sym_value v;
    bo_status st = parse_rvalue(p, &v);
    if (st != BO_OK) {
        if (v.kind == SYM_OBJECT && v.obj) {
            scene__pobject_free(v.obj);
            free(v.obj);
        }
        return st;
    }
    bool numeric = v.kind == SYM_FLOAT || v.kind == SYM_VECTOR || v.kind == SYM_COLOUR;
    uint32_t scope = dir->id == DIR_LOCAL ? p->n_stack - 1 : 0;
    TRY(scene__symtab_set(&p->syms, name.text, name.len, scope, &v, p->err));
    if (numeric && p->tok.kind != TOK_SEMI) {
        scene__warn_at(p, name.file, name.line, name.col,
                       "All #declares of float, vector, and color require semi-colon ';' at "
                       "end");
    }
    return BO_OK;
}

bo_status scene__directive(parser *p) {
    token dir = p->tok;
    p->in_directive = true;
    TRY(scene__next(p));
    if (dir.id == DIR_VERSION) {
        TRY(parse_version(p, &dir));
    } else {
        TRY(parse_declare(p, &dir));
    }
    if (p->tok.kind == TOK_SEMI) {
        TRY(scene__next(p));
    }
    p->in_directive = false;
    ++p->n_statements;
    return BO_OK;
}
