/* POV-Ray scene text: header, camera, light, background, texture, mesh2. */
#include "pov_write.h"

#include <ctype.h>
#include <stdlib.h>

/* The shortest of %.15g, %.16g, %.17g that reads back as v: 0.05, not
 * 0.050000000000000003. Returns buf (at least 32 bytes). */
static const char *num(char *buf, double v) {
    for (int digits = 15; digits < 17; ++digits) {
        (void)snprintf(buf, 32, "%.*g", digits, v);
        if (strtod(buf, NULL) == v) {
            return buf;
        }
    }
    (void)snprintf(buf, 32, "%.17g", v);
    return buf;
}

void pov__write_header(FILE *f, const char *comment) {
    (void)fputs("#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n", f);
    if (comment) {
        (void)fputs("// ", f);
        for (const char *c = comment; *c; ++c) {
            /* A newline in a file name would end the comment. */
            (void)fputc(iscntrl((unsigned char)*c) ? '?' : *c, f);
        }
        (void)fputc('\n', f);
    }
}

void pov__write_vector(FILE *f, const double v[3]) {
    char a[32], b[32], c[32];
    (void)fprintf(f, "<%s, %s, %s>", num(a, v[0]), num(b, v[1]), num(c, v[2]));
}

void pov__write_camera_look_at(FILE *f, const double location[3], const double look_at[3],
                               double angle, uint32_t width, uint32_t height) {
    (void)fputs("camera {\n  perspective\n  location ", f);
    pov__write_vector(f, location);
    char a[32];
    (void)fprintf(f, "\n  right x*%u/%u\n  angle %s\n  look_at ", width, height, num(a, angle));
    pov__write_vector(f, look_at);
    (void)fputs("\n}\n", f);
}

void pov__write_light(FILE *f, const double position[3], const double colour[3]) {
    (void)fputs("light_source { ", f);
    pov__write_vector(f, position);
    (void)fputs(" color rgb ", f);
    pov__write_vector(f, colour);
    (void)fputs(" }\n", f);
}

void pov__write_light_source(FILE *f, const pov__light *l) {
    (void)fputs("light_source { ", f);
    pov__write_vector(f, l->position);
    (void)fputs(" color rgb ", f);
    pov__write_vector(f, l->colour);
    if (l->shadowless) {
        (void)fputs(" shadowless", f);
    }
    if (l->fade_distance > 0.0) {
        char a[32], b[32];
        (void)fprintf(f, " fade_distance %s fade_power %s", num(a, l->fade_distance),
                      num(b, l->fade_power));
    }
    (void)fputs(" }\n", f);
}

void pov__write_number(FILE *f, double v) {
    char a[32];
    (void)fputs(num(a, v), f);
}

void pov__write_background(FILE *f, const double colour[3]) {
    (void)fputs("background { color rgb ", f);
    pov__write_vector(f, colour);
    (void)fputs(" }\n", f);
}

void pov__write_texture(FILE *f, const pov__texture *t, int indent) {
    (void)fprintf(f, "%*stexture { pigment { color rgb ", indent, "");
    pov__write_vector(f, t->pigment);
    char a[32], d[32];
    (void)fprintf(f, " } finish { ambient %s diffuse %s", num(a, t->ambient), num(d, t->diffuse));
    if (t->phong > 0.0) {
        (void)fprintf(f, " phong %s", num(a, t->phong));
    }
    if (t->specular > 0.0) {
        (void)fprintf(f, " specular %s", num(a, t->specular));
    }
    if (t->brilliance > 0.0) {
        (void)fprintf(f, " brilliance %s", num(a, t->brilliance));
    }
    (void)fputs(" } }\n", f);
}

/* One float vector per line, "<x,y,z>" with %.9g (float round trip), comma-separated. */
static void write_float_vectors(FILE *f, const char *name, const float *v, uint32_t n) {
    (void)fprintf(f, "  %s { %u", name, n);
    for (uint32_t i = 0; i < n; ++i) {
        const float *p = v + 3 * (size_t)i;
        (void)fprintf(f, ",\n    <%.9g,%.9g,%.9g>", (double)p[0], (double)p[1], (double)p[2]);
    }
    (void)fputs("\n  }\n", f);
}

void pov__write_mesh2(FILE *f, const pov__mesh2 *m, const pov__texture *tex,
                      const char *modifiers) {
    (void)fputs("mesh2 {\n", f);
    write_float_vectors(f, "vertex_vectors", m->positions, m->n_vertices);
    if (m->normals) {
        write_float_vectors(f, "normal_vectors", m->normals, m->n_vertices);
    }
    (void)fprintf(f, "  face_indices { %u", m->n_triangles);
    for (uint32_t t = 0; t < m->n_triangles; ++t) {
        const uint32_t *ix = m->indices + 3 * (size_t)t;
        (void)fprintf(f, ",\n    <%u,%u,%u>", ix[0], ix[1], ix[2]);
    }
    (void)fputs("\n  }\n", f);
    if (tex) {
        pov__write_texture(f, tex, 2);
    }
    if (modifiers) {
        (void)fprintf(f, "  %s\n", modifiers);
    }
    (void)fputs("}\n", f);
}
