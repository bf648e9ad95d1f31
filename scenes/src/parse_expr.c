/* Float, vector and colour expressions: + - * /, unary signs, parentheses, <a, b, ...>,
 * constants, the common functions, declared identifiers, and .x/.y/.z access.
 *
 * Vectors combine component-wise (as in POV-Ray: <1,2,3>*<2,2,2> = <2,4,6>) and a float
 * meeting a vector is promoted to every component. Every result is checked: an overflow
 * (1e300*1e300), a division by zero or a NaN (sqrt(-1)) is an error at the operator or
 * function, not a value that travels on. Nesting through ( and < is counted against the
 * parser's depth cap; sums, products and sign runs are loops. */
#include "parse_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* POV-Ray's conversion constants. */
#define POV_PI      3.1415926535897932384626
#define POV_PI_180  0.01745329251994329576

static bo_status parse_sum(parser *p, pvalue *out);

static void set_float(pvalue *v, double f) {
    v->kind = VAL_FLOAT;
    v->n = 1;
    v->v[0] = f;
}

static void set_vec(pvalue *v, uint32_t n, double a, double b, double c) {
    v->kind = VAL_VECTOR;
    v->n = n;
    v->v[0] = a;
    v->v[1] = b;
    v->v[2] = c;
    v->v[3] = 0.0;
    v->v[4] = 0.0;
}

static bool all_finite(const pvalue *v) {
    for (uint32_t i = 0; i < v->n; ++i) {
        if (!isfinite(v->v[i])) {
            return false;
        }
    }
    return true;
}

static bo_status not_finite(parser *p, const token *at, const char *what) {
    char name[48];
    snprintf(name, sizeof name, "%.*s", at->len > 40 ? 40 : (int)at->len, at->text);
    return scene__error_at(p, at, BO_ERR_PARSE, "%s '%s' gives %s", what, name,
                           "a result that is not a finite number (overflow or NaN)");
}

bool scene__starts_expr(const parser *p) {
    switch (p->tok.kind) {
        case TOK_NUMBER:
        case TOK_LPAREN:
        case TOK_LT:
        case TOK_MINUS:
        case TOK_PLUS:
        case TOK_IDENT: return true;
        case TOK_KEYWORD:
            switch ((kw_id)p->tok.id) {
                case KW_PI: case KW_TAU: case KW_X: case KW_Y: case KW_Z: case KW_U: case KW_V:
                case KW_TRUE: case KW_FALSE: case KW_YES: case KW_NO: case KW_ON: case KW_OFF:
                case KW_ABS: case KW_ACOS: case KW_ASIN: case KW_ATAN: case KW_ATAN2:
                case KW_CEIL: case KW_COS: case KW_DEGREES: case KW_DIV: case KW_EXP:
                case KW_FLOOR: case KW_INT: case KW_LN: case KW_LOG: case KW_MAX: case KW_MIN:
                case KW_MOD: case KW_POW: case KW_RADIANS: case KW_SIN: case KW_SQRT:
                case KW_TAN: case KW_VCROSS: case KW_VDOT: case KW_VLENGTH: case KW_VNORMALIZE:
                    return true;
                default: return false;
            }
        default: return false;
    }
}

/* ---- functions ---------------------------------------------------------------------------- */

/* Arguments of a call, the keyword already consumed and '(' current. */
static bo_status parse_args(parser *p, const token *fn, pvalue *args, uint32_t max,
                            uint32_t *n) {
    TRY(scene__enter(p, &p->tok));
    TRY(scene__expect(p, TOK_LPAREN, "'(' after a function name"));
    *n = 0;
    for (;;) {
        pvalue scratch;
        pvalue *a = *n < max ? &args[*n] : &scratch;
        TRY(parse_sum(p, a));
        ++*n;
        bool comma;
        TRY(scene__accept(p, TOK_COMMA, &comma));
        if (!comma) {
            break;
        }
    }
    if (*n > max) {
        return scene__error_at(p, fn, BO_ERR_PARSE, "too many arguments to '%s' (at most %u)",
                               scene__keyword_name((kw_id)fn->id), max);
    }
    TRY(scene__expect(p, TOK_RPAREN, "')' to close the function call"));
    scene__leave(p);
    return BO_OK;
}

static bo_status want_floats(parser *p, const token *fn, const pvalue *a, uint32_t n,
                             uint32_t lo, uint32_t hi) {
    const char *name = scene__keyword_name((kw_id)fn->id);
    if (n < lo || n > hi) {
        if (lo == hi) {
            return scene__error_at(p, fn, BO_ERR_PARSE, "'%s' takes %u argument%s, found %u",
                                   name, lo, lo == 1 ? "" : "s", n);
        }
        return scene__error_at(p, fn, BO_ERR_PARSE, "'%s' takes at least %u arguments, found %u",
                               name, lo, n);
    }
    for (uint32_t i = 0; i < n; ++i) {
        if (a[i].kind != VAL_FLOAT) {
            return scene__error_at(p, fn, BO_ERR_PARSE,
                                   "'%s' takes floats, argument %u is a vector", name, i + 1);
        }
    }
    return BO_OK;
}

static bo_status want_vectors(parser *p, const token *fn, pvalue *a, uint32_t n,
                              uint32_t count) {
    const char *name = scene__keyword_name((kw_id)fn->id);
    if (n != count) {
        return scene__error_at(p, fn, BO_ERR_PARSE, "'%s' takes %u argument%s, found %u", name,
                               count, count == 1 ? "" : "s", n);
    }
    for (uint32_t i = 0; i < n; ++i) {
        if (a[i].kind == VAL_FLOAT) {
            double f = a[i].v[0];
            set_vec(&a[i], 3, f, f, f);
        } else if (a[i].n != 3) {
            return scene__error_at(p, fn, BO_ERR_PARSE, "'%s' takes 3-component vectors", name);
        }
    }
    return BO_OK;
}

#define MAX_ARGS 16

static bo_status parse_call(parser *p, pvalue *out) {
    token fn = p->tok;
    pvalue a[MAX_ARGS];
    uint32_t n = 0;
    TRY(scene__next(p));
    TRY(parse_args(p, &fn, a, MAX_ARGS, &n));
    kw_id k = (kw_id)fn.id;
    double r = 0.0;
    switch (k) {
        case KW_MIN:
        case KW_MAX:
            TRY(want_floats(p, &fn, a, n, 2, MAX_ARGS));
            r = a[0].v[0];
            for (uint32_t i = 1; i < n; ++i) {
                r = k == KW_MIN ? fmin(r, a[i].v[0]) : fmax(r, a[i].v[0]);
            }
            break;
        case KW_ATAN2:
        case KW_MOD:
        case KW_POW:
        case KW_DIV:
            TRY(want_floats(p, &fn, a, n, 2, 2));
            if ((k == KW_MOD || k == KW_DIV) && a[1].v[0] == 0.0) {
                return scene__error_at(p, &fn, BO_ERR_PARSE, "division by zero in '%s'",
                                       scene__keyword_name(k));
            }
            r = k == KW_ATAN2 ? atan2(a[0].v[0], a[1].v[0])
                : k == KW_MOD ? fmod(a[0].v[0], a[1].v[0])
                : k == KW_POW ? pow(a[0].v[0], a[1].v[0])
                              : trunc(a[0].v[0] / a[1].v[0]);
            break;
        case KW_VLENGTH:
        case KW_VNORMALIZE:
            TRY(want_vectors(p, &fn, a, n, 1));
            r = sqrt(a[0].v[0] * a[0].v[0] + a[0].v[1] * a[0].v[1] + a[0].v[2] * a[0].v[2]);
            if (k == KW_VNORMALIZE) {
                if (r == 0.0) {
                    return scene__error_at(p, &fn, BO_ERR_PARSE,
                                           "vnormalize of a zero-length vector");
                }
                set_vec(out, 3, a[0].v[0] / r, a[0].v[1] / r, a[0].v[2] / r);
                return all_finite(out) ? BO_OK : not_finite(p, &fn, "function");
            }
            break;
        case KW_VDOT:
            TRY(want_vectors(p, &fn, a, n, 2));
            r = a[0].v[0] * a[1].v[0] + a[0].v[1] * a[1].v[1] + a[0].v[2] * a[1].v[2];
            break;
        case KW_VCROSS:
            TRY(want_vectors(p, &fn, a, n, 2));
            set_vec(out, 3, a[0].v[1] * a[1].v[2] - a[0].v[2] * a[1].v[1],
                    a[0].v[2] * a[1].v[0] - a[0].v[0] * a[1].v[2],
                    a[0].v[0] * a[1].v[1] - a[0].v[1] * a[1].v[0]);
            return all_finite(out) ? BO_OK : not_finite(p, &fn, "function");
        default: {
            TRY(want_floats(p, &fn, a, n, 1, 1));
            double x = a[0].v[0];
            switch (k) {
                case KW_ABS: r = fabs(x); break;
                case KW_ACOS: r = acos(x); break;
                case KW_ASIN: r = asin(x); break;
                case KW_ATAN: r = atan(x); break;
                case KW_CEIL: r = ceil(x); break;
                case KW_COS: r = cos(x); break;
                case KW_DEGREES: r = x / POV_PI_180; break;
                case KW_EXP: r = exp(x); break;
                case KW_FLOOR: r = floor(x); break;
                case KW_INT: r = trunc(x); break;
                case KW_LN: r = log(x); break;
                case KW_LOG: r = log10(x); break;
                case KW_RADIANS: r = x * POV_PI_180; break;
                case KW_SIN: r = sin(x); break;
                case KW_SQRT: r = sqrt(x); break;
                case KW_TAN: r = tan(x); break;
                default:
                    return scene__error_at(p, &fn, BO_ERR_INTERNAL, "function '%s' unhandled",
                                           scene__keyword_name(k));
            }
        }
    }
    set_float(out, r);
    return isfinite(r) ? BO_OK : not_finite(p, &fn, "function");
}

/* ---- primaries ---------------------------------------------------------------------------- */

/* Mesh data is almost all plain literals like <1.5, -2, 3e-2>: the lexer reads those in
 * one go (scene__lexer_vector), straight from the text after the '<'. True with *v set
 * and the innermost file's lexer just past the '>', p->tok still the '<' (the caller
 * fetches the next token); false, nothing consumed, for anything else or when the '<'
 * would exceed the nesting cap (parse_vector_literal reports that). */
static bool fast_vector(parser *p, pvalue *v) {
    if (p->tok.kind != TOK_LT || p->depth >= p->opt.max_nesting) {
        return false;
    }
    lexer *lx = &p->stack[p->n_stack - 1].lx;
    if (lx->p != p->tok.text + 1 || lx->file != p->tok.file) {
        return false; /* not where the '<' left it (cannot happen: tokens come in order) */
    }
    v->kind = VAL_VECTOR;
    memset(v->v, 0, sizeof v->v);
    return scene__lexer_vector(lx, v->v, &v->n);
}

static bo_status parse_vector_literal(parser *p, pvalue *out) {
    token open = p->tok;
    if (fast_vector(p, out)) {
        return scene__next(p);
    }
    TRY(scene__enter(p, &open));
    out->kind = VAL_VECTOR;
    out->n = 0;
    memset(out->v, 0, sizeof out->v);
    TRY(scene__next(p));
    for (;;) {
        pvalue c;
        token at = p->tok;
        TRY(parse_sum(p, &c));
        if (c.kind != VAL_FLOAT) {
            return scene__error_at(p, &at, BO_ERR_PARSE,
                                   "expected a float as vector component, found a vector");
        }
        if (out->n == 5) {
            return scene__error_at(p, &at, BO_ERR_PARSE, "a vector has at most 5 components");
        }
        out->v[out->n++] = c.v[0];
        if (p->tok.kind != TOK_COMMA) {
            break;
        }
        TRY(scene__next(p));
    }
    if (p->tok.kind != TOK_GT) {
        char what[64];
        snprintf(what, sizeof what, "',' or '>' to close the vector opened at %u:%u", open.line,
                 open.col);
        return scene__expected(p, what);
    }
    if (out->n < 2) {
        return scene__error_at(p, &open, BO_ERR_PARSE, "a vector needs 2 to 5 components");
    }
    scene__leave(p);
    return scene__next(p);
}

static bo_status parse_ident(parser *p, pvalue *out) {
    const symbol *s = scene__symtab_find(&p->syms, p->tok.text, p->tok.len);
    if (!s || (s->val.kind != SYM_FLOAT && s->val.kind != SYM_VECTOR &&
               s->val.kind != SYM_COLOUR)) {
        return scene__expected(p, "a float or vector expression");
    }
    *out = s->val.num;
    return scene__next(p);
}

static bo_status parse_primary(parser *p, pvalue *out) {
    switch (p->tok.kind) {
        case TOK_NUMBER:
            set_float(out, p->tok.num);
            return scene__next(p);
        case TOK_LT: return parse_vector_literal(p, out);
        case TOK_IDENT: return parse_ident(p, out);
        case TOK_LPAREN: {
            token open = p->tok;
            TRY(scene__enter(p, &open));
            TRY(scene__next(p));
            TRY(parse_sum(p, out));
            if (p->tok.kind != TOK_RPAREN) {
                char what[64];
                snprintf(what, sizeof what, "')' to close the '(' at %u:%u", open.line, open.col);
                return scene__expected(p, what);
            }
            scene__leave(p);
            return scene__next(p);
        }
        case TOK_KEYWORD:
            switch ((kw_id)p->tok.id) {
                case KW_PI: set_float(out, POV_PI); break;
                case KW_TAU: set_float(out, 2.0 * POV_PI); break;
                case KW_TRUE: case KW_YES: case KW_ON: set_float(out, 1.0); break;
                case KW_FALSE: case KW_NO: case KW_OFF: set_float(out, 0.0); break;
                case KW_X: set_vec(out, 3, 1, 0, 0); break;
                case KW_Y: set_vec(out, 3, 0, 1, 0); break;
                case KW_Z: set_vec(out, 3, 0, 0, 1); break;
                case KW_U: set_vec(out, 2, 1, 0, 0); break;
                case KW_V: set_vec(out, 2, 0, 1, 0); break;
                default:
                    if (scene__starts_expr(p)) {
                        return parse_call(p, out);
                    }
                    return scene__expected(p, "a float or vector expression");
            }
            return scene__next(p);
        default: return scene__expected(p, "a float or vector expression");
    }
}

/* .x .y .z (.u .v, .red .green .blue) after a primary (out). */
static bo_status postfix_tail(parser *p, pvalue *out) {
    while (p->tok.kind == TOK_DOT) {
        token dot = p->tok;
        TRY(scene__next(p));
        int c = -1;
        if (p->tok.kind == TOK_KEYWORD) {
            switch ((kw_id)p->tok.id) {
                case KW_X: case KW_U: case KW_RED: c = 0; break;
                case KW_Y: case KW_V: case KW_GREEN: c = 1; break;
                case KW_Z: case KW_BLUE: c = 2; break;
                default: break;
            }
        }
        if (c < 0) {
            return scene__expected(p, "x, y, z, u, v, red, green or blue after '.'");
        }
        if (out->kind == VAL_FLOAT || (uint32_t)c >= out->n) {
            return scene__error_at(p, &dot, BO_ERR_PARSE, "'.' needs a vector with that component");
        }
        set_float(out, out->v[c]);
        TRY(scene__next(p));
    }
    return BO_OK;
}

static bo_status parse_postfix(parser *p, pvalue *out) {
    TRY(parse_primary(p, out));
    return postfix_tail(p, out);
}

static bo_status parse_unary(parser *p, pvalue *out) {
    bool neg = false;
    while (p->tok.kind == TOK_MINUS || p->tok.kind == TOK_PLUS) {
        neg ^= p->tok.kind == TOK_MINUS;
        TRY(scene__next(p));
    }
    TRY(parse_postfix(p, out));
    if (neg) {
        for (uint32_t i = 0; i < out->n; ++i) {
            out->v[i] = -out->v[i];
        }
    }
    return BO_OK;
}

/* ---- binary operators ---------------------------------------------------------------------- */

/* Brings a and b to the same shape: a float meets a vector by promotion. */
static bo_status unify(parser *p, const token *op, pvalue *a, pvalue *b) {
    if (a->kind == VAL_FLOAT && b->kind != VAL_FLOAT) {
        double f = a->v[0];
        a->n = b->n;
        for (uint32_t i = 0; i < b->n; ++i) {
            a->v[i] = f;
        }
        a->kind = b->kind;
    } else if (b->kind == VAL_FLOAT && a->kind != VAL_FLOAT) {
        double f = b->v[0];
        b->n = a->n;
        for (uint32_t i = 0; i < a->n; ++i) {
            b->v[i] = f;
        }
        b->kind = a->kind;
    }
    if (a->n != b->n) {
        return scene__error_at(p, op, BO_ERR_PARSE,
                               "vectors of %u and %u components cannot be combined", a->n, b->n);
    }
    if (b->kind == VAL_COLOUR) {
        a->kind = VAL_COLOUR;
    }
    return BO_OK;
}

static bo_status apply(parser *p, const token *op, pvalue *a, pvalue *b) {
    TRY(unify(p, op, a, b));
    for (uint32_t i = 0; i < a->n; ++i) {
        switch (op->kind) {
            case TOK_PLUS: a->v[i] += b->v[i]; break;
            case TOK_MINUS: a->v[i] -= b->v[i]; break;
            case TOK_STAR: a->v[i] *= b->v[i]; break;
            default:
                if (b->v[i] == 0.0) {
                    return scene__error_at(p, op, BO_ERR_PARSE, "division by zero");
                }
                a->v[i] /= b->v[i];
                break;
        }
    }
    return all_finite(a) ? BO_OK : not_finite(p, op, "operator");
}

/* '*' and '/' after a first factor (out). */
static bo_status product_tail(parser *p, pvalue *out) {
    while (p->tok.kind == TOK_STAR || p->tok.kind == TOK_SLASH) {
        token op = p->tok;
        pvalue rhs;
        TRY(scene__next(p));
        TRY(parse_unary(p, &rhs));
        TRY(apply(p, &op, out, &rhs));
    }
    return BO_OK;
}

static bo_status parse_product(parser *p, pvalue *out) {
    TRY(parse_unary(p, out));
    return product_tail(p, out);
}

/* '+' and '-' after a first term (out). */
static bo_status sum_tail(parser *p, pvalue *out) {
    while (p->tok.kind == TOK_PLUS || p->tok.kind == TOK_MINUS) {
        token op = p->tok;
        pvalue rhs;
        TRY(scene__next(p));
        TRY(parse_product(p, &rhs));
        TRY(apply(p, &op, out, &rhs));
    }
    return BO_OK;
}

static bo_status parse_sum(parser *p, pvalue *out) {
    TRY(parse_product(p, out));
    return sum_tail(p, out);
}

/* ---- entry points ---------------------------------------------------------------------------- */

bo_status scene__parse_value(parser *p, pvalue *out) {
    return parse_sum(p, out);
}

bo_status scene__parse_float(parser *p, double *out) {
    token at = p->tok;
    pvalue v;
    TRY(parse_sum(p, &v));
    if (v.kind != VAL_FLOAT) {
        return scene__error_at(p, &at, BO_ERR_PARSE, "expected a float, found a %u-component %s",
                               v.n, v.kind == VAL_COLOUR ? "colour" : "vector");
    }
    *out = v.v[0];
    return BO_OK;
}

static bo_status vector3_result(parser *p, const token *at, const pvalue *v, double out[3]) {
    if (v->kind == VAL_FLOAT) {
        out[0] = out[1] = out[2] = v->v[0];
        return BO_OK;
    }
    if (v->n != 3) {
        return scene__error_at(p, at, BO_ERR_PARSE, "expected a 3-component vector, found %u "
                               "components", v->n);
    }
    memcpy(out, v->v, sizeof(double) * 3);
    return BO_OK;
}

/* The rest of parse_sum after a vector literal read by fast_vector (p->tok its '<'):
 * the token after '>', then any postfix, product and sum operators. */
static bo_status after_fast_vector(parser *p, pvalue *v) {
    TRY(scene__next(p));
    TRY(postfix_tail(p, v));
    TRY(product_tail(p, v));
    return sum_tail(p, v);
}

bo_status scene__parse_vector3(parser *p, double out[3]) {
    token at = p->tok;
    pvalue v;
    if (fast_vector(p, &v)) {
        TRY(after_fast_vector(p, &v));
    } else {
        TRY(parse_sum(p, &v));
    }
    return vector3_result(p, &at, &v, out);
}

bo_status scene__parse_vector3_entry(parser *p, double out[3], bool *sep) {
    token at = p->tok;
    pvalue v;
    *sep = false;
    if (!fast_vector(p, &v)) {
        TRY(parse_sum(p, &v));
    } else if (v.n == 3 && scene__next_lt(p)) {
        /* ", <" or " <" followed: the '<' of the next entry is current */
        memcpy(out, v.v, sizeof(double) * 3);
        *sep = true;
        return BO_OK;
    } else {
        TRY(after_fast_vector(p, &v));
    }
    return vector3_result(p, &at, &v, out);
}
