/* Parse speed of a big generated mesh2 (a wavy grid, POV-Ray-like number formatting):
 *   parse_speed [N_SIDE [MIN_MB_PER_S]]
 * Prints MB/s (best of 5 parses, one core, from memory: no file I/O in the timing) and
 * fails when below MIN_MB_PER_S (default 0: report only). */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "scenes/scene_parse.h"

typedef struct sbuf {
    char *s;
    size_t n, cap;
} sbuf;

static void put(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#include <stdarg.h>
static void put(sbuf *b, const char *fmt, ...) {
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int k = vsnprintf(b->s + b->n, b->cap - b->n, fmt, ap);
        va_end(ap);
        if (k >= 0 && (size_t)k < b->cap - b->n) {
            b->n += (size_t)k;
            return;
        }
        b->cap = b->cap * 2 + 1024;
        b->s = realloc(b->s, b->cap);
        if (!b->s) {
            abort();
        }
    }
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
    int side = argc > 1 ? atoi(argv[1]) : 224;
    double min_rate = argc > 2 ? atof(argv[2]) : 0.0;
    sbuf b = {0};
    put(&b, "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n");
    put(&b, "camera { location <0, 5, -10> look_at <0, 0, 0> right x*4/3 angle 50 }\n");
    put(&b, "light_source { <10, 20, -10> color rgb <1, 1, 1> }\nmesh2 {\n");
    int nv = (side + 1) * (side + 1);
    put(&b, "  vertex_vectors { %d,\n", nv);
    for (int j = 0; j <= side; ++j) {
        for (int i = 0; i <= side; ++i) {
            double x = -5.0 + 10.0 * i / side, z = -5.0 + 10.0 * j / side;
            put(&b, "    <%g, %g, %g>,\n", x, 0.3 * sin(3 * x) * cos(2 * z), z);
        }
    }
    put(&b, "  }\n  normal_vectors { %d,\n", nv);
    for (int j = 0; j <= side; ++j) {
        for (int i = 0; i <= side; ++i) {
            double x = -5.0 + 10.0 * i / side, z = -5.0 + 10.0 * j / side;
            double nx = -0.9 * cos(3 * x) * cos(2 * z), nz = 0.6 * sin(3 * x) * sin(2 * z);
            double l = sqrt(nx * nx + 1 + nz * nz);
            put(&b, "    <%g, %g, %g>,\n", nx / l, 1 / l, nz / l);
        }
    }
    put(&b, "  }\n  face_indices { %d,\n", 2 * side * side);
    for (int j = 0; j < side; ++j) {
        for (int i = 0; i < side; ++i) {
            int a = j * (side + 1) + i, c = a + side + 1;
            put(&b, "    <%d, %d, %d>, <%d, %d, %d>,\n", a, a + 1, c + 1, a, c + 1, c);
        }
    }
    put(&b, "  }\n  texture { pigment { color rgb <0.8, 0.8, 0.8> } }\n}\n");
    double best = 1e30;
    for (int rep = 0; rep < 5; ++rep) {
        scene *s = NULL;
        bo_error err;
        bo_error_clear(&err);
        double t0 = now();
        if (scene_parse_string(b.s, b.n, "speed.pov", NULL, &s, NULL, &err) != BO_OK) {
            fprintf(stderr, "parse failed: %u:%u: %s\n", err.line, err.column, err.message);
            return 1;
        }
        double t = now() - t0;
        best = t < best ? t : best;
        scene_destroy(s);
    }
    double mb = (double)b.n / 1e6;
    double rate = mb / best;
    printf("mesh2 %d triangles, %.2f MB: best %.4f s = %.1f MB/s\n", 2 * side * side, mb, best,
           rate);
    free(b.s);
    if (rate < min_rate) {
        fprintf(stderr, "FAIL: %.1f MB/s is below %.1f MB/s\n", rate, min_rate);
        return 1;
    }
    return 0;
}
