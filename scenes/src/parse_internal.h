/* The parser context and what the parse_*.c files share. Private to the scenes module.
 *
 * Structure: parser.c owns the context, the token stream (include stack, directive
 * dispatch) and the top-level statement loop; each parse_*.c file reads one topic.
 * Every reader returns bo_status and stops at the first error, which lives in p->err
 * (first error wins). Nesting of blocks and parenthesised expressions is counted in
 * p->depth and capped at opt.max_nesting, so no input can drive the recursion deep.
 * Union and object blocks are the exception: POV-Ray nests them to any depth, so
 * parse_union.c reads them with an explicit heap stack (capped at
 * opt.max_object_nesting) and they do not count in p->depth. */
#ifndef SCENES_PARSE_INTERNAL_H
#define SCENES_PARSE_INTERNAL_H

#include <stdbool.h>
#include <stdint.h>

#include "core/mat4.h"
#include "core/scene.h"
#include "core/status.h"
#include "lexer.h"
#include "scenes/scene_parse.h"

#define TRY(expr)                                                                               \
    do {                                                                                        \
        bo_status try_st_ = (expr);                                                             \
        if (try_st_ != BO_OK) {                                                                 \
            return try_st_;                                                                     \
        }                                                                                       \
    } while (0)

/* POV-Ray's EPSILON. */
#define PARSE_EPS 1e-10

/* ---- values ---------------------------------------------------------------------------- */

typedef enum val_kind { VAL_FLOAT, VAL_VECTOR, VAL_COLOUR } val_kind;

/* A float, a vector of 2..5 components, or an rgb colour (3 components). */
typedef struct pvalue {
    val_kind kind;
    uint32_t n;
    double v[5];
} pvalue;

typedef enum leaf_kind { LEAF_MESH, LEAF_TRIANGLE, LEAF_SMOOTH_TRIANGLE } leaf_kind;

/* One primitive of an object: a mesh placement or a plain triangle. Unions are kept as
 * flat lists of leaves: a union only passes its transforms, texture and no_shadow on. */
typedef struct leaf {
    leaf_kind kind;
    bool has_texture;
    bool no_shadow;
    bool zero_normal; /* smooth_triangle written with a zero normal: degenerate */
    scene_material tex;
    uint32_t mesh_idx; /* LEAF_MESH: scene mesh */
    mat4 m;            /* LEAF_MESH: object to world */
    double p[9];       /* triangles: corners, world space so far */
    double n[9];       /* smooth_triangle: normals, unit */
    uint32_t file, line, col; /* the statement, for warnings */
} leaf;

typedef struct pobject {
    leaf *leaves;
    uint32_t n, cap;
    bool is_union;
    bool has_texture; /* a union's own texture, passed to leaves without one */
    scene_material tex;
} pobject;

typedef enum sym_kind {
    SYM_FLOAT,
    SYM_VECTOR,
    SYM_COLOUR,
    SYM_PIGMENT,
    SYM_FINISH,
    SYM_TEXTURE,
    SYM_OBJECT
} sym_kind;

typedef struct sym_value {
    sym_kind kind;
    pvalue num;         /* SYM_FLOAT, SYM_VECTOR, SYM_COLOUR */
    scene_material mat; /* SYM_PIGMENT (pigment), SYM_FINISH (finish terms), SYM_TEXTURE */
    pobject *obj;       /* SYM_OBJECT, owned by the symbol */
} sym_value;

typedef struct symbol {
    char *name;
    uint32_t len;
    uint32_t scope;
    uint32_t next; /* next symbol in the hash chain, UINT32_MAX at the end */
    sym_value val;
} symbol;

typedef struct symtab {
    symbol *syms;
    uint32_t n, cap;
    uint32_t *buckets; /* SYMTAB_BUCKETS heads */
} symtab;

/* ---- the parser ------------------------------------------------------------------------- */

typedef struct src_file {
    char *name; /* shown in messages: the path as opened */
    char *dir;  /* folder its includes are looked up in, "" = none allowed */
    char *real; /* canonical path, for cycle detection; NULL for a string */
    char *data; /* owned file contents, or NULL for a borrowed string */
    size_t len;
} src_file;

typedef struct open_file {
    lexer lx;
    uint32_t file;        /* index in files[] */
    uint32_t incl_line;   /* where it was included from (for the cycle message) */
} open_file;

typedef struct parser {
    scene_parse_options opt;
    scene *sc;
    scene_warnings *warnings;
    bo_error *err;

    src_file *files; /* every file read, kept until the end: tokens point into them */
    uint32_t n_files, cap_files;
    open_file *stack; /* files being read, innermost last */
    uint32_t n_stack, cap_stack;
    char *confine_root; /* confined mode: canonical folder of the main scene */

    token tok; /* the current token (directives already handled) */
    uint32_t depth;
    bool in_directive;
    uint32_t n_statements; /* statements and directives seen, for "#version first" */
    /* A top-level object statement was read, even one that placed nothing (its triangles
     * dropped as degenerate): POV-Ray still has the object, for "No objects in scene.". */
    bool any_object;
    bool colors_defined;
    uint32_t camera_line, camera_col;
    symtab syms;
} parser;

/* parser.c: the token stream */
bo_status scene__next(parser *p);
/* The file name of a token, for messages. */
const char *scene__file_name(const parser *p, uint32_t file);
/* "'}'", "'mesh2'", "identifier 'Foo'", "number '3.5'", "end of file", ... into buf. */
const char *scene__describe(const parser *p, const token *t, char *buf, size_t size);
/* Fails at the current token: "expected WHAT, found TOKEN" (or "unsupported ..." when the
 * token is a POV-Ray keyword we do not read). */
bo_status scene__expected(parser *p, const char *what);
/* Fails at token t with a formatted message. */
bo_status scene__error_at(parser *p, const token *t, bo_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
void scene__warn_at(parser *p, uint32_t file, uint32_t line, uint32_t col, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;
/* For the fast paths, right after a vector literal that scene__lexer_vector read (the
 * innermost file's lexer is where that left it): when only blanks and an optional ','
 * come before the next '<', makes that '<' current (the ',' consumed) and returns true;
 * otherwise false, nothing consumed (the caller goes on with scene__next). */
bool scene__next_lt(parser *p);
bool scene__is_kw(const parser *p, kw_id kw);
/* Consumes the current token if it is `kind`; *found says whether it was. */
bo_status scene__accept(parser *p, tok_kind kind, bool *found);
bo_status scene__expect(parser *p, tok_kind kind, const char *what);
/* '{' after a keyword; counts nesting. *open gets the keyword token for "opened at". */
bo_status scene__open_block(parser *p, const token *kw);
/* '}' for a block opened by kw: "expected '}' to close mesh2 opened at 10:3, found ..." */
bo_status scene__close_block(parser *p, const token *kw);
/* The same for the '{' and '}' of a union or object block, not counted in p->depth:
 * parse_union.c keeps those levels on its own stack. */
bo_status scene__open_object_block(parser *p, const token *kw);
bo_status scene__close_object_block(parser *p, const token *kw);
bo_status scene__enter(parser *p, const token *at);
void scene__leave(parser *p);

/* parse_directive.c: #version, #declare, #local (#include is in parser.c) */
bo_status scene__directive(parser *p);

/* parse_symbols.c */
void scene__symtab_free(symtab *t);
/* Innermost visible symbol of that name, or NULL. */
symbol *scene__symtab_find(const symtab *t, const char *name, size_t len);
/* Defines (or redefines) name in `scope`, taking ownership of val (its object). */
bo_status scene__symtab_set(symtab *t, const char *name, size_t len, uint32_t scope,
                            sym_value *val, bo_error *err);
/* Drops every symbol of scope >= scope. */
void scene__symtab_pop(symtab *t, uint32_t scope);
const char *scene__sym_kind_name(sym_kind k);

/* parse_expr.c */
bo_status scene__parse_value(parser *p, pvalue *out);
bo_status scene__parse_float(parser *p, double *out);
/* A vector of 3 (a float is promoted to <f,f,f>). */
bo_status scene__parse_vector3(parser *p, double out[3]);
/* scene__parse_vector3 for an entry of a list whose entries may be separated by
 * commas: the same value, errors and tokens consumed, but when a plain <x, y, z>
 * literal is followed by an optional ',' and the next entry's '<', it takes the ','
 * too and sets *sep (p->tok is that '<'); with *sep false the caller accepts the
 * optional comma itself. */
bo_status scene__parse_vector3_entry(parser *p, double out[3], bool *sep /* out */);
/* True when the current token can start a numeric expression. */
bool scene__starts_expr(const parser *p);

/* parse_texture.c */
/* Optional color/colour keyword, then rgb VECTOR or a colour expression. */
bo_status scene__parse_colour(parser *p, double out[3]);
bool scene__starts_colour(const parser *p);
bo_status scene__parse_pigment(parser *p, double rgb[3]);
bo_status scene__parse_finish(parser *p, scene_material *m);
/* texture { ... } with the keyword current; m is modified in place (start from a copy
 * of what the texture is based on). */
bo_status scene__parse_texture(parser *p, scene_material *m);

/* parse_camera.c */
bo_status scene__parse_camera(parser *p);
bo_status scene__parse_light(parser *p);
bo_status scene__parse_background(parser *p);
bo_status scene__parse_global_settings(parser *p);

/* parse_union.c */
/* Parses one object statement (mesh, mesh2, triangle, smooth_triangle, union, object)
 * into *out (empty on entry). Nesting of unions and objects costs heap, not C stack. */
bo_status scene__parse_object(parser *p, pobject *out);

/* parse_object.c */
bool scene__starts_object(const parser *p);
/* triangle or smooth_triangle with the keyword current, into *out (empty on entry). A
 * degenerate one is warned about and dropped (*out is left with no leaf), as POV-Ray
 * does with a standalone triangle. */
bo_status scene__parse_triangle(parser *p, pobject *out);
/* A union's own texture goes to its leaves that have none; then it is spent. Does
 * nothing for an object that is not a union. */
void scene__inherit_texture(pobject *o);
void scene__pobject_free(pobject *o);
bo_status scene__pobject_copy(const pobject *src, pobject *dst, bo_error *err);
bo_status scene__pobject_add_leaf(pobject *o, const leaf *l, bo_error *err);
/* Object modifiers up to the closing '}' (not consumed). */
bo_status scene__parse_object_mods(parser *p, pobject *o);
/* The end of a mesh or mesh2 statement opened at kw: out becomes one placement of scene
 * mesh mesh_idx, then the object modifiers and the closing '}' are read. */
bo_status scene__finish_mesh_object(parser *p, pobject *out, const token *kw, uint32_t mesh_idx);
/* translate/rotate/scale/matrix at the current token into *t. *found false if none. */
bo_status scene__parse_transform(parser *p, mat4 *t, bool *found);
/* Places a top-level object into the scene (instances, materials, plain-triangle meshes). */
bo_status scene__place_object(parser *p, pobject *o);

/* parse_mesh.c, parse_mesh2.c: parse the statement into a new scene mesh and a leaf. */
bo_status scene__parse_mesh(parser *p, pobject *out);
bo_status scene__parse_mesh2(parser *p, pobject *out);
/* Shared by both: POV-Ray's rules for a normal written in a mesh: a zero one (every
 * component < 1e-10) gets x = 1 (the others kept), with a warning at t naming kind
 * ("mesh", "mesh2") unless *warned (then set: once per mesh); then normalized. */
void scene__mesh_normal(parser *p, const token *t, double n[3], const char *kind,
                        bool *warned);
/* POV-Ray's Degenerate(): |(P1-P2) x (P3-P2)| == 0, in double. */
bool scene__degenerate(const double p1[3], const double p2[3], const double p3[3]);

/* Makes room for `need` elements of `elem` bytes in *arr (capacity *cap, doubling). */
bool scene__reserve(void **arr, size_t *cap, size_t need, size_t elem);
/* Shading flags of a face from its three unit normals: POV-Ray's equal-normals rule
 * (both squared differences N1-N2 and N1-N3 <= 1e-10) gives SCENE_TRI_FLAT. */
bool scene__normals_equal(const double n1[3], const double n2[3], const double n3[3]);

/* parse_include.c: locating and reading files */
/* Resolves an include name to a path to open (*path owned by the caller) and its
 * canonical form (*real). Errors at token t. */
bo_status scene__include_resolve(parser *p, const token *t, const char *name, char **path,
                                 char **real);
/* Reads a whole file (at most max bytes). Errors name the path. */
bo_status scene__read_file(const char *path, uint64_t max, char **data, size_t *len,
                           bo_error *err);
/* malloc for a large buffer that is filled once and read through (file text, mesh
 * arrays): free() it, realloc it. From 2 MiB on Linux, 2 MiB-aligned and advised to use
 * transparent huge pages. */
void *scene__alloc_large(size_t size);
/* realloc for such a buffer of old_size bytes (p NULL: scene__alloc_large): one that
 * grows to 2 MiB or more moves to a new scene__alloc_large buffer. NULL on failure, p
 * untouched. */
void *scene__realloc_large(void *p, size_t old_size, size_t new_size);
/* The canonical absolute form of path, or NULL (errno set). */
char *scene__realpath(const char *path);
/* The folder part of path ("" for a bare name, "." is not added). */
char *scene__dirname(const char *path);

/* colors_inc.c */
bo_status scene__define_colors_inc(parser *p);

/* scene_warnings.c */
bo_status scene__warnings_add(scene_warnings *w, uint32_t max_stored, const char *file,
                              uint32_t line, uint32_t col, const char *message);

#endif
