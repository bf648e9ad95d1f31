/* union and object { }: objects nested in objects, read with an explicit stack.
 *
 * POV-Ray nests unions and object wrappers to any depth, so reading them by recursion
 * would let a scene overflow the C stack. Instead there is one heap frame per open union
 * or object block (at most opt.max_object_nesting), and every leaf of the statement goes
 * into one list in source order: an open frame's leaves are the tail of that list from
 * its `start`. A union's modifiers and texture then act on that range in place, and a
 * finished child is already where its parent wants it, so nothing is copied from level
 * to level. Leaves (mesh, mesh2, triangle, smooth_triangle) and declared objects are read
 * whole by their own parsers, whose blocks count in p->depth; union and object blocks do
 * not. A #declare met inside a union reads its value with a walk of its own. */
#include "parse_internal.h"

#include <stdlib.h>
#include <string.h>

typedef enum frame_kind { FRAME_UNION, FRAME_OBJECT } frame_kind;

typedef struct frame {
    frame_kind kind;
    token kw;            /* the union or object keyword, for messages */
    uint32_t start;      /* its first leaf in the walk's list */
    uint32_t n_children; /* union: children read so far */
    /* is_union, has_texture, tex. A union's own; an object { } takes those of what it
     * wraps, whose modifiers it continues. No leaves: they are in the list. */
    pobject hdr;
} frame;

typedef struct walk {
    pobject all; /* every leaf read so far; becomes the result */
    frame *frames;
    uint32_t n_frames, cap_frames;
} walk;

/* The object whose header is hdr and whose leaves are the list from start on, as a
 * pobject that borrows the list: modifiers may change its leaves, never add any. */
static pobject range_view(const walk *w, uint32_t start, const pobject *hdr) {
    pobject v = *hdr;
    v.leaves = w->all.leaves + start;
    v.n = v.cap = w->all.n - start;
    return v;
}

/* The header of o: everything but its leaves. */
static pobject header_of(const pobject *o) {
    pobject h = *o;
    h.leaves = NULL;
    h.n = h.cap = 0;
    return h;
}

static bo_status append_leaves(parser *p, walk *w, const pobject *o) {
    for (uint32_t i = 0; i < o->n; ++i) {
        TRY(scene__pobject_add_leaf(&w->all, &o->leaves[i], p->err));
    }
    return BO_OK;
}

/* union or object with the keyword current: reads up to past the '{' and pushes a frame. */
static bo_status push_frame(parser *p, walk *w, frame_kind kind) {
    token kw = p->tok;
    TRY(scene__next(p));
    if (p->tok.kind == TOK_LBRACE && w->n_frames >= p->opt.max_object_nesting) {
        return scene__error_at(p, &p->tok, BO_ERR_LIMIT,
                               "objects nested deeper than %u levels (union and object blocks)",
                               p->opt.max_object_nesting);
    }
    TRY(scene__open_object_block(p, &kw));
    if (w->n_frames == w->cap_frames) {
        /* The cap keeps this far from overflowing: it is at most 2^32 - 1 frames. */
        uint32_t cap = w->cap_frames ? w->cap_frames * 2 : 16;
        frame *nf = cap > w->cap_frames ? realloc(w->frames, sizeof *nf * cap) : NULL;
        if (!nf) {
            return bo_error_set(p->err, BO_ERR_NOMEM, "out of memory (objects nested %u deep)",
                                w->n_frames);
        }
        w->frames = nf;
        w->cap_frames = cap;
    }
    frame *f = &w->frames[w->n_frames++];
    memset(f, 0, sizeof *f);
    f->kind = kind;
    f->kw = kw;
    f->start = w->all.n;
    f->hdr.is_union = kind == FRAME_UNION;
    return BO_OK;
}

/* The innermost frame's modifiers and '}': it becomes a finished object (*done, its
 * leaves from *start on) and is popped. */
static bo_status pop_frame(parser *p, walk *w, pobject *done /* out */,
                           uint32_t *start /* out */) {
    frame *f = &w->frames[w->n_frames - 1];
    if (f->kind == FRAME_UNION && f->n_children < 2) {
        scene__warn_at(p, f->kw.file, f->kw.line, f->kw.col,
                       "Should have at least 2 objects in csg.");
    }
    pobject v = range_view(w, f->start, &f->hdr);
    TRY(scene__parse_object_mods(p, &v));
    TRY(scene__close_object_block(p, &f->kw));
    *done = header_of(&v);
    *start = f->start;
    --w->n_frames;
    return BO_OK;
}

/* A leaf statement, read whole into the list; *done gets its header. */
static bo_status read_leaf(parser *p, walk *w, pobject *done /* out */) {
    pobject one = {0};
    bo_status st;
    switch ((kw_id)p->tok.id) {
        case KW_MESH: st = scene__parse_mesh(p, &one); break;
        case KW_MESH2: st = scene__parse_mesh2(p, &one); break;
        default: st = scene__parse_triangle(p, &one); break;
    }
    if (st == BO_OK) {
        st = append_leaves(p, w, &one);
    }
    *done = header_of(&one);
    scene__pobject_free(&one);
    return st;
}

/* Inside object { }: a declared object, read whole into the list. */
static bo_status read_declared(parser *p, walk *w, const pobject *obj,
                               pobject *done /* out */) {
    TRY(append_leaves(p, w, obj));
    *done = header_of(obj);
    return scene__next(p);
}

/* The current token starts an object. A leaf or an object { Name } is read up to where
 * its enclosing frame takes over (*complete true, *done its header); a union or object
 * block is opened instead (*complete false), and a union with no children closed at
 * once (*complete true again). */
static bo_status begin_object(parser *p, walk *w, pobject *done /* out */,
                              bool *complete /* out */) {
    *complete = false;
    if (scene__is_kw(p, KW_UNION)) {
        TRY(push_frame(p, w, FRAME_UNION));
        if (scene__starts_object(p)) {
            return BO_OK;
        }
        uint32_t start;
        *complete = true;
        return pop_frame(p, w, done, &start);
    }
    if (scene__is_kw(p, KW_OBJECT)) {
        TRY(push_frame(p, w, FRAME_OBJECT));
        const symbol *s = p->tok.kind == TOK_IDENT
                              ? scene__symtab_find(&p->syms, p->tok.text, p->tok.len)
                              : NULL;
        if (s && s->val.kind == SYM_OBJECT) {
            *complete = true;
            return read_declared(p, w, s->val.obj, done);
        }
        if (scene__starts_object(p)) {
            return BO_OK;
        }
        return scene__expected(p, "an object identifier");
    }
    *complete = true;
    return read_leaf(p, w, done);
}

/* An object just finished (header done, its leaves the list from start on): it joins
 * the innermost frame, and every frame it completes is closed in turn. *more: a union
 * waits for its next child, which the current token starts. */
static bo_status end_object(parser *p, walk *w, pobject done, uint32_t start,
                            bool *more /* out */) {
    for (;;) {
        if (w->n_frames == 0) {
            pobject leaves = w->all;
            w->all = done;
            w->all.leaves = leaves.leaves;
            w->all.n = leaves.n;
            w->all.cap = leaves.cap;
            *more = false;
            return BO_OK;
        }
        frame *f = &w->frames[w->n_frames - 1];
        if (f->kind == FRAME_UNION) {
            /* The child can no longer change: its texture goes to its leaves now. */
            pobject child = range_view(w, start, &done);
            scene__inherit_texture(&child);
            ++f->n_children;
            if (scene__starts_object(p)) {
                *more = true;
                return BO_OK;
            }
        } else {
            f->hdr = done;
        }
        TRY(pop_frame(p, w, &done, &start));
    }
}

static bo_status walk_object(parser *p, walk *w) {
    for (;;) {
        pobject done;
        bool complete, more;
        uint32_t start = w->all.n;
        TRY(begin_object(p, w, &done, &complete));
        if (complete) {
            TRY(end_object(p, w, done, start, &more));
            if (!more) {
                return BO_OK;
            }
        }
    }
}

bo_status scene__parse_object(parser *p, pobject *out) {
    if (!scene__starts_object(p)) {
        return scene__expected(p, "an object");
    }
    walk w;
    memset(&w, 0, sizeof w);
    bo_status st = walk_object(p, &w);
    free(w.frames);
    if (st != BO_OK) {
        scene__pobject_free(&w.all);
        return st;
    }
    *out = w.all;
    return BO_OK;
}
