/* The warning list a parse appends to: owned strings, a storage cap, a total count. */
#include "scenes/scene_parse.h"

#include <stdlib.h>
#include <string.h>

struct scene_warnings {
    scene_warning *items;
    size_t n, cap;
    uint64_t total;
};

bo_status scene__warnings_add(scene_warnings *w, uint32_t max_stored, const char *file,
                              uint32_t line, uint32_t col, const char *message);

bo_status scene_warnings_create(scene_warnings **out, bo_error *err) {
    *out = calloc(1, sizeof **out);
    return *out ? BO_OK : bo_error_set(err, BO_ERR_NOMEM, "out of memory");
}

void scene_warnings_destroy(scene_warnings *w) {
    if (!w) {
        return;
    }
    for (size_t i = 0; i < w->n; ++i) {
        free((char *)w->items[i].file);
        free((char *)w->items[i].message);
    }
    free(w->items);
    free(w);
}

size_t scene_warnings_count(const scene_warnings *w) {
    return w->n;
}

const scene_warning *scene_warnings_get(const scene_warnings *w, size_t i) {
    return &w->items[i];
}

uint64_t scene_warnings_total(const scene_warnings *w) {
    return w->total;
}

static char *dup(const char *s) {
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) {
        memcpy(d, s, n);
    }
    return d;
}

bo_status scene__warnings_add(scene_warnings *w, uint32_t max_stored, const char *file,
                              uint32_t line, uint32_t col, const char *message) {
    ++w->total;
    if (w->n >= max_stored) {
        return BO_OK;
    }
    if (w->n == w->cap) {
        size_t cap = w->cap ? w->cap * 2 : 16;
        scene_warning *ni = realloc(w->items, sizeof *ni * cap);
        if (!ni) {
            return BO_ERR_NOMEM;
        }
        w->items = ni;
        w->cap = cap;
    }
    scene_warning *it = &w->items[w->n];
    it->file = dup(file);
    it->message = dup(message);
    if (!it->file || !it->message) {
        free((char *)it->file);
        free((char *)it->message);
        return BO_ERR_NOMEM;
    }
    it->line = line;
    it->column = col;
    ++w->n;
    return BO_OK;
}
