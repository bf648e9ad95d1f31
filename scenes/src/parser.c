/* The parser context, the token stream with its include stack, error helpers, the
 * top-level statement loop, and the public entry points. */
#include "parse_internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_MAX_BYTES (UINT64_C(2) << 30)
#define DEFAULT_MAX_NESTING 64
#define DEFAULT_MAX_OBJECT_NESTING 100000

void scene_parse_options_defaults(scene_parse_options *opt) {
    memset(opt, 0, sizeof *opt);
    opt->max_include_depth = 16;
    opt->max_nesting = DEFAULT_MAX_NESTING;
    opt->max_object_nesting = DEFAULT_MAX_OBJECT_NESTING;
    opt->max_file_bytes = DEFAULT_MAX_BYTES;
    opt->max_warnings = 1000;
}

const char *scene__file_name(const parser *p, uint32_t file) {
    return file < p->n_files ? p->files[file].name : "?";
}

/* ---- messages -------------------------------------------------------------------------- */

static void clip(char *dst, size_t size, const char *s, size_t n) {
    size_t max = size > 48 ? 40 : size / 2;
    if (n > max) {
        snprintf(dst, size, "%.*s...", (int)max, s);
    } else {
        snprintf(dst, size, "%.*s", (int)n, s);
    }
}

const char *scene__describe(const parser *p, const token *t, char *buf, size_t size) {
    char text[64];
    clip(text, sizeof text, t->text, t->len);
    switch (t->kind) {
        case TOK_EOF: snprintf(buf, size, "end of file"); break;
        case TOK_NUMBER: snprintf(buf, size, "number '%s'", text); break;
        case TOK_STRING: snprintf(buf, size, "string \"%s\"", text); break;
        case TOK_DIRECTIVE: snprintf(buf, size, "'#%s'", text); break;
        case TOK_IDENT: {
            const symbol *s = scene__symtab_find(&p->syms, t->text, t->len);
            snprintf(buf, size, "%s identifier '%s'",
                     s ? scene__sym_kind_name(s->val.kind) : "undeclared", text);
            break;
        }
        default: snprintf(buf, size, "'%s'", text); break;
    }
    return buf;
}

bo_status scene__error_at(parser *p, const token *t, bo_status status, const char *fmt, ...) {
    char msg[BO_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return bo_error_set_at(p->err, status, scene__file_name(p, t->file), t->line, t->col, "%s",
                           msg);
}

bo_status scene__expected(parser *p, const char *what) {
    const token *t = &p->tok;
    if (t->kind == TOK_KEYWORD) {
        kw_category c = scene__keyword_category((kw_id)t->id);
        const char *name = scene__keyword_name((kw_id)t->id);
        if (c == KWC_UNSUP_OBJECT) {
            return scene__error_at(p, t, BO_ERR_PARSE,
                                   "unsupported object '%s': only mesh, mesh2, triangle, "
                                   "smooth_triangle, union and object are read",
                                   name);
        }
        if (c == KWC_UNSUPPORTED) {
            return scene__error_at(p, t, BO_ERR_PARSE, "unsupported keyword '%s' (expected %s)",
                                   name, what);
        }
    }
    char found[96];
    return scene__error_at(p, t, BO_ERR_PARSE, "expected %s, found %s", what,
                           scene__describe(p, t, found, sizeof found));
}

void scene__warn_at(parser *p, uint32_t file, uint32_t line, uint32_t col, const char *fmt,
                    ...) {
    if (!p->warnings) {
        return;
    }
    char msg[BO_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* A warning that cannot be stored (out of memory) is dropped: it must not fail the
     * parse, and the total still counts it. */
    (void)scene__warnings_add(p->warnings, p->opt.max_warnings, scene__file_name(p, file), line,
                              col, msg);
}

/* ---- the token stream ------------------------------------------------------------------ */

static bo_status add_file(parser *p, src_file *f, uint32_t *idx) {
    if (p->n_files == p->cap_files) {
        uint32_t cap = p->cap_files ? p->cap_files * 2 : 8;
        src_file *nf = realloc(p->files, sizeof *nf * cap);
        if (!nf) {
            return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
        }
        p->files = nf;
        p->cap_files = cap;
    }
    *idx = p->n_files;
    p->files[p->n_files++] = *f;
    memset(f, 0, sizeof *f);
    return BO_OK;
}

static void free_file(src_file *f) {
    free(f->name);
    free(f->dir);
    free(f->real);
    free(f->data);
}

static bo_status push_file(parser *p, uint32_t file, const char *data, size_t len,
                           uint32_t incl_line) {
    if (p->n_stack == p->cap_stack) {
        uint32_t cap = p->cap_stack ? p->cap_stack * 2 : 4;
        open_file *ns = realloc(p->stack, sizeof *ns * cap);
        if (!ns) {
            return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
        }
        p->stack = ns;
        p->cap_stack = cap;
    }
    open_file *of = &p->stack[p->n_stack++];
    scene__lexer_init(&of->lx, data, len, file, p->files[file].name);
    of->file = file;
    of->incl_line = incl_line;
    return BO_OK;
}

static char *dup_n(const char *s, size_t n) {
    char *d = malloc(n + 1);
    if (d) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

/* "a.pov -> b.inc -> a.pov" for the files open plus the one that closes the cycle. */
static void cycle_chain(const parser *p, const char *again, char *buf, size_t size) {
    size_t used = 0;
    buf[0] = '\0';
    for (uint32_t i = 0; i < p->n_stack && used + 1 < size; ++i) {
        int n = snprintf(buf + used, size - used, "%s -> ", p->files[p->stack[i].file].name);
        if (n < 0) {
            return;
        }
        used += (size_t)n < size - used ? (size_t)n : size - used - 1;
    }
    if (used + 1 < size) {
        snprintf(buf + used, size - used, "%s", again);
    }
}

/* #include "name": the directive token is current in the lexer stream. */
static bo_status handle_include(parser *p, const token *dir) {
    token name_tok;
    lexer *lx = &p->stack[p->n_stack - 1].lx;
    TRY(scene__lexer_next(lx, &name_tok, p->err));
    name_tok.file = p->stack[p->n_stack - 1].file;
    if (name_tok.kind != TOK_STRING) {
        p->tok = name_tok;
        return scene__expected(p, "a file name string after #include");
    }
    char *name = dup_n(name_tok.text, name_tok.len);
    if (!name) {
        return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
    }
    if (strcmp(name, "colors.inc") == 0) {
        free(name);
        return scene__define_colors_inc(p);
    }
    if (p->n_stack >= p->opt.max_include_depth) {
        free(name);
        return scene__error_at(p, dir, BO_ERR_LIMIT, "includes nested deeper than %u files",
                               p->opt.max_include_depth);
    }
    src_file f = {0};
    bo_status st = scene__include_resolve(p, &name_tok, name, &f.name, &f.real);
    free(name);
    if (st != BO_OK) {
        return st;
    }
    for (uint32_t i = 0; i < p->n_stack; ++i) {
        const char *r = p->files[p->stack[i].file].real;
        if (r && strcmp(r, f.real) == 0) {
            char chain[BO_ERROR_MESSAGE_MAX - 32];
            cycle_chain(p, f.name, chain, sizeof chain);
            free_file(&f);
            return scene__error_at(p, dir, BO_ERR_PARSE, "include cycle: %s", chain);
        }
    }
    st = scene__read_file(f.name, p->opt.max_file_bytes, &f.data, &f.len, p->err);
    if (st == BO_OK) {
        f.dir = scene__dirname(f.name);
        if (!f.dir) {
            st = bo_error_set(p->err, BO_ERR_NOMEM, "out of memory");
        }
    }
    if (st != BO_OK) {
        /* The read error names the path; give it the position of the #include too. */
        if (p->err && p->err->line == 0) {
            snprintf(p->err->file, sizeof p->err->file, "%s", scene__file_name(p, dir->file));
            p->err->line = dir->line;
            p->err->column = dir->col;
        }
        free_file(&f);
        return st;
    }
    uint32_t idx;
    const char *data = f.data;
    size_t len = f.len;
    st = add_file(p, &f, &idx);
    if (st != BO_OK) {
        free_file(&f);
        return st;
    }
    return push_file(p, idx, data, len, dir->line);
}

/* The next token of the stream: include files are entered and left here, so that an
 * #include can stand anywhere (inside a mesh2, say) as in POV-Ray. */
static bo_status raw_next(parser *p) {
    for (;;) {
        open_file *of = &p->stack[p->n_stack - 1];
        TRY(scene__lexer_next(&of->lx, &p->tok, p->err));
        p->tok.file = of->file;
        if (p->tok.kind == TOK_EOF && p->n_stack > 1) {
            /* #local names live until the end of the file that declared them. */
            scene__symtab_pop(&p->syms, p->n_stack - 1);
            --p->n_stack;
            continue;
        }
        if (p->tok.kind == TOK_DIRECTIVE) {
            if (p->tok.id == DIR_UNSUPPORTED) {
                char name[64];
                clip(name, sizeof name, p->tok.text, p->tok.len);
                return scene__error_at(p, &p->tok, BO_ERR_PARSE, "unsupported directive '#%s'",
                                       name);
            }
            if (p->tok.id == DIR_INCLUDE) {
                token dir = p->tok;
                TRY(handle_include(p, &dir));
                ++p->n_statements;
                continue;
            }
        }
        return BO_OK;
    }
}

bo_status scene__next(parser *p) {
    TRY(raw_next(p));
    /* Inside a directive, the next directive is left current: the directive reader stops
     * there and the loop below handles it once the first is done. */
    while (p->tok.kind == TOK_DIRECTIVE && !p->in_directive) {
        TRY(scene__directive(p));
    }
    return BO_OK;
}

bool scene__next_lt(parser *p) {
    open_file *of = &p->stack[p->n_stack - 1];
    if (!scene__lexer_next_lt(&of->lx, &p->tok)) {
        return false;
    }
    p->tok.file = of->file;
    return true;
}

bool scene__is_kw(const parser *p, kw_id kw) {
    return p->tok.kind == TOK_KEYWORD && p->tok.id == (int)kw;
}

bo_status scene__accept(parser *p, tok_kind kind, bool *found) {
    *found = p->tok.kind == kind;
    return *found ? scene__next(p) : BO_OK;
}

bo_status scene__expect(parser *p, tok_kind kind, const char *what) {
    if (p->tok.kind != kind) {
        return scene__expected(p, what);
    }
    return scene__next(p);
}

bo_status scene__enter(parser *p, const token *at) {
    if (++p->depth > p->opt.max_nesting) {
        return scene__error_at(p, at, BO_ERR_LIMIT, "nesting deeper than %u levels",
                               p->opt.max_nesting);
    }
    return BO_OK;
}

void scene__leave(parser *p) {
    --p->depth;
}

static bo_status open_brace(parser *p, const token *kw, bool counted) {
    if (p->tok.kind != TOK_LBRACE) {
        char what[64];
        char name[48];
        clip(name, sizeof name, kw->text, kw->len);
        snprintf(what, sizeof what, "'{' after %s", name);
        return scene__expected(p, what);
    }
    if (counted) {
        TRY(scene__enter(p, &p->tok));
    }
    return scene__next(p);
}

static bo_status close_brace(parser *p, const token *kw, bool counted) {
    if (p->tok.kind != TOK_RBRACE) {
        char what[BO_ERROR_FILE_MAX + 96], name[48];
        clip(name, sizeof name, kw->text, kw->len);
        if (kw->file != p->tok.file) {
            snprintf(what, sizeof what, "'}' to close %s opened at %s:%u:%u", name,
                     scene__file_name(p, kw->file), kw->line, kw->col);
        } else {
            snprintf(what, sizeof what, "'}' to close %s opened at %u:%u", name, kw->line,
                     kw->col);
        }
        return scene__expected(p, what);
    }
    if (counted) {
        scene__leave(p);
    }
    return scene__next(p);
}

bo_status scene__open_block(parser *p, const token *kw) {
    return open_brace(p, kw, true);
}

bo_status scene__close_block(parser *p, const token *kw) {
    return close_brace(p, kw, true);
}

bo_status scene__open_object_block(parser *p, const token *kw) {
    return open_brace(p, kw, false);
}

bo_status scene__close_object_block(parser *p, const token *kw) {
    return close_brace(p, kw, false);
}

/* ---- statements -------------------------------------------------------------------------- */

static bo_status parse_statement(parser *p) {
    if (p->tok.kind == TOK_KEYWORD) {
        switch ((kw_id)p->tok.id) {
            case KW_CAMERA: return scene__parse_camera(p);
            case KW_LIGHT_SOURCE: return scene__parse_light(p);
            case KW_BACKGROUND: return scene__parse_background(p);
            case KW_GLOBAL_SETTINGS: return scene__parse_global_settings(p);
            default: break;
        }
    }
    if (scene__starts_object(p)) {
        pobject o = {0};
        bo_status st = scene__parse_object(p, &o);
        if (st == BO_OK) {
            p->any_object = true;
            st = scene__place_object(p, &o);
        }
        scene__pobject_free(&o);
        return st;
    }
    return scene__expected(p, "an object, light_source, camera, background, global_settings "
                              "or directive");
}

/* Drops meshes no instance uses (declared but never placed) and renumbers the rest. */
static void prune_meshes(scene *s) {
    uint32_t *map = calloc((size_t)s->n_meshes + 1, sizeof *map);
    if (!map) {
        return; /* keeping unused meshes is harmless */
    }
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        map[s->instances[i].mesh_idx] = 1;
    }
    uint32_t n = 0;
    for (uint32_t m = 0; m < s->n_meshes; ++m) {
        if (map[m]) {
            s->meshes[n] = s->meshes[m];
            map[m] = n++;
        } else {
            scene_mesh_free(&s->meshes[m]);
        }
    }
    s->n_meshes = n;
    for (uint32_t i = 0; i < s->n_instances; ++i) {
        s->instances[i].mesh_idx = map[s->instances[i].mesh_idx];
    }
    free(map);
}

static bo_status parse_all(parser *p) {
    TRY(scene__next(p));
    while (p->tok.kind != TOK_EOF) {
        TRY(parse_statement(p));
        ++p->n_statements;
    }
    scene *s = p->sc;
    if (!p->any_object && s->n_lights == 0) {
        /* POV-Ray's own check, made before its version and gamma ones, over its object
         * list, which holds the light sources too. It goes on and renders the background.
         * Given at the end of the main file, where it is noticed. */
        scene__warn_at(p, p->tok.file, p->tok.line, p->tok.col, "No objects in scene.");
    }
    if (!s->has_version) {
        scene__warn_at(p, 0, 1, 1,
                       "no #version: POV-Ray 3.7 reads the scene in 3.6 mode (legacy gamma "
                       "unless assumed_gamma is given)");
    } else if (s->version >= 3.7 && !s->has_assumed_gamma) {
        scene__warn_at(p, 0, 1, 1,
                       "no assumed_gamma: POV-Ray 3.7 assumes 1.0 and warns (\"Possible Parse "
                       "Error\")");
    }
    prune_meshes(s);
    bo_error chk;
    bo_error_clear(&chk);
    if (scene_check(s, &chk) != BO_OK) {
        return bo_error_set(p->err, BO_ERR_INTERNAL, "parser built an invalid scene: %s",
                            chk.message);
    }
    return BO_OK;
}

static void parser_free(parser *p) {
    for (uint32_t i = 0; i < p->n_files; ++i) {
        free_file(&p->files[i]);
    }
    free(p->files);
    free(p->stack);
    free(p->confine_root);
    scene__symtab_free(&p->syms);
}

/* Runs the parse of main file `f` (data set, name set); takes f. */
static bo_status run(src_file *f, const scene_parse_options *opt, scene **out,
                     scene_warnings *warnings, bo_error *err) {
    parser p;
    memset(&p, 0, sizeof p);
    if (opt) {
        p.opt = *opt;
    } else {
        scene_parse_options_defaults(&p.opt);
    }
    if (p.opt.max_nesting == 0) {
        p.opt.max_nesting = DEFAULT_MAX_NESTING;
    }
    if (p.opt.max_object_nesting == 0) {
        p.opt.max_object_nesting = DEFAULT_MAX_OBJECT_NESTING;
    }
    if (p.opt.max_include_depth == 0) {
        p.opt.max_include_depth = 16;
    }
    p.warnings = warnings;
    p.err = err;
    *out = NULL;
    bo_status st = BO_OK;
    const char *data = f->data;
    size_t len = f->len;
    uint32_t idx = 0;
    if (p.opt.confined && f->dir && f->dir[0] != '\0') {
        p.confine_root = scene__realpath(f->dir);
        if (!p.confine_root) {
            st = bo_error_set(err, BO_ERR_IO, "%s: cannot resolve the scene folder '%s'",
                              f->name, f->dir);
            free_file(f);
            goto done;
        }
    }
    st = add_file(&p, f, &idx);
    if (st != BO_OK) {
        free_file(f);
        goto done;
    }
    st = scene_create(&p.sc, err);
    if (st == BO_OK) {
        st = push_file(&p, idx, data, len, 0);
    }
    if (st == BO_OK) {
        st = parse_all(&p);
    }
done:
    if (st == BO_OK) {
        *out = p.sc;
    } else {
        scene_destroy(p.sc);
    }
    parser_free(&p);
    return st;
}

bo_status scene_parse_file(const char *path, const scene_parse_options *opt, scene **out,
                           scene_warnings *warnings, bo_error *err) {
    *out = NULL;
    scene_parse_options def;
    if (!opt) {
        scene_parse_options_defaults(&def);
        opt = &def;
    }
    src_file f = {0};
    f.name = dup_n(path, strlen(path));
    f.dir = scene__dirname(path);
    if (!f.name || !f.dir) {
        free_file(&f);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    if (f.dir[0] == '\0') {
        free(f.dir);
        f.dir = dup_n(".", 1);
    }
    f.real = scene__realpath(path);
    bo_status st = scene__read_file(path, opt->max_file_bytes, &f.data, &f.len, err);
    if (st == BO_OK && !f.real) {
        st = bo_error_set(err, BO_ERR_IO, "%s: cannot resolve the path", path);
    }
    if (st != BO_OK || !f.dir) {
        free_file(&f);
        return st != BO_OK ? st : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    return run(&f, opt, out, warnings, err);
}

bo_status scene_parse_string(const char *text, size_t len, const char *name,
                             const scene_parse_options *opt, scene **out,
                             scene_warnings *warnings, bo_error *err) {
    *out = NULL;
    src_file f = {0};
    const char *base = opt ? opt->base_dir : NULL;
    name = name ? name : "<string>";
    f.name = dup_n(name, strlen(name));
    f.dir = dup_n(base ? base : "", base ? strlen(base) : 0);
    /* A private copy: tokens and file data stay valid however the caller reuses text. */
    f.data = scene__alloc_large(len + 1);
    if (!f.name || !f.dir || !f.data) {
        free_file(&f);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    if (len) {
        memcpy(f.data, text, len);
    }
    f.len = len;
    return run(&f, opt, out, warnings, err);
}
