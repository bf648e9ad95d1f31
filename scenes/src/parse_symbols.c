/* The identifier table of #declare and #local: a hash of chains, newest first, so the
 * innermost definition of a name is found first and a file's #locals drop off the front
 * of their chains when the file ends. */
#include "parse_internal.h"

#include <stdlib.h>
#include <string.h>

#define SYMTAB_BUCKETS 1024u
#define NO_SYM         UINT32_MAX

static uint32_t name_hash(const char *s, size_t len) {
    uint32_t h = 2166136261u;
    for (size_t i = 0; i < len; ++i) {
        h = (h ^ (unsigned char)s[i]) * 16777619u;
    }
    return h & (SYMTAB_BUCKETS - 1);
}

static void value_free(sym_value *v) {
    if (v->kind == SYM_OBJECT && v->obj) {
        scene__pobject_free(v->obj);
        free(v->obj);
    }
    v->obj = NULL;
}

void scene__symtab_free(symtab *t) {
    for (uint32_t i = 0; i < t->n; ++i) {
        free(t->syms[i].name);
        value_free(&t->syms[i].val);
    }
    free(t->syms);
    free(t->buckets);
    memset(t, 0, sizeof *t);
}

symbol *scene__symtab_find(const symtab *t, const char *name, size_t len) {
    if (!t->buckets) {
        return NULL;
    }
    for (uint32_t i = t->buckets[name_hash(name, len)]; i != NO_SYM; i = t->syms[i].next) {
        symbol *s = &t->syms[i];
        if (s->len == len && memcmp(s->name, name, len) == 0) {
            return s;
        }
    }
    return NULL;
}

bo_status scene__symtab_set(symtab *t, const char *name, size_t len, uint32_t scope,
                            sym_value *val, bo_error *err) {
    if (!t->buckets) {
        t->buckets = malloc(sizeof *t->buckets * SYMTAB_BUCKETS);
        if (!t->buckets) {
            value_free(val);
            return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        }
        memset(t->buckets, 0xff, sizeof *t->buckets * SYMTAB_BUCKETS);
    }
    uint32_t h = name_hash(name, len);
    for (uint32_t i = t->buckets[h]; i != NO_SYM; i = t->syms[i].next) {
        symbol *s = &t->syms[i];
        if (s->scope == scope && s->len == len && memcmp(s->name, name, len) == 0) {
            value_free(&s->val);
            s->val = *val;
            val->obj = NULL;
            return BO_OK;
        }
    }
    /* Chains stay ordered by scope, innermost first: a #declare (outer scope) of a name
     * that is also #local in an inner file is linked behind the inner one, so lookups
     * keep finding the inner one until its file ends. */
    if (t->n == t->cap) {
        uint32_t cap = t->cap ? t->cap * 2 : 64;
        symbol *ns = cap > t->cap ? realloc(t->syms, sizeof *ns * cap) : NULL;
        if (!ns) {
            value_free(val);
            return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        }
        t->syms = ns;
        t->cap = cap;
    }
    char *copy = malloc(len + 1);
    if (!copy) {
        value_free(val);
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    memcpy(copy, name, len);
    copy[len] = '\0';
    uint32_t idx = t->n++;
    symbol *s = &t->syms[idx];
    s->name = copy;
    s->len = (uint32_t)len;
    s->scope = scope;
    s->val = *val;
    val->obj = NULL;
    /* Insert before the first entry of a scope <= ours. */
    uint32_t *link = &t->buckets[h];
    while (*link != NO_SYM && t->syms[*link].scope > scope) {
        link = &t->syms[*link].next;
    }
    s->next = *link;
    *link = idx;
    return BO_OK;
}

void scene__symtab_pop(symtab *t, uint32_t scope) {
    if (!t->buckets) {
        return;
    }
    /* Unlink every symbol of an inner scope, then compact the array. Files end rarely,
     * so a full pass is fine. */
    for (uint32_t b = 0; b < SYMTAB_BUCKETS; ++b) {
        uint32_t *link = &t->buckets[b];
        while (*link != NO_SYM) {
            if (t->syms[*link].scope >= scope) {
                *link = t->syms[*link].next;
            } else {
                link = &t->syms[*link].next;
            }
        }
    }
    uint32_t *map = malloc(sizeof *map * ((size_t)t->n + 1));
    uint32_t n = 0;
    for (uint32_t i = 0; i < t->n; ++i) {
        if (t->syms[i].scope >= scope) {
            free(t->syms[i].name);
            t->syms[i].name = NULL;
            value_free(&t->syms[i].val);
            if (map) {
                map[i] = NO_SYM;
            }
        } else {
            if (map) {
                map[i] = n;
                t->syms[n++] = t->syms[i];
            } else {
                ++n; /* no memory to compact: freed entries stay, unlinked */
            }
        }
    }
    if (!map) {
        return;
    }
    for (uint32_t i = 0; i < n; ++i) {
        if (t->syms[i].next != NO_SYM) {
            t->syms[i].next = map[t->syms[i].next];
        }
    }
    for (uint32_t b = 0; b < SYMTAB_BUCKETS; ++b) {
        if (t->buckets[b] != NO_SYM) {
            t->buckets[b] = map[t->buckets[b]];
        }
    }
    t->n = n;
    free(map);
}

const char *scene__sym_kind_name(sym_kind k) {
    switch (k) {
        case SYM_FLOAT: return "float";
        case SYM_VECTOR: return "vector";
        case SYM_COLOUR: return "colour";
        case SYM_PIGMENT: return "pigment";
        case SYM_FINISH: return "finish";
        case SYM_TEXTURE: return "texture";
        case SYM_OBJECT: return "object";
    }
    return "?";
}
