/* The stiff-scene generators: one function per kind, over pov_gen_mesh and pov_write. */
#include "pov_generate.h"

#include "pov_gen_internal.h"

#include <inttypes.h>
#include <math.h>
#include <string.h>

#define PI POV_GEN_PI

typedef pov__gen_ctx gen_ctx;

typedef struct gen_kind_row {
    const char *name;
    uint32_t min_size, max_size, default_size;
    bo_status (*run)(gen_ctx *g, bo_error *err);
} gen_kind_row;

static const double white[3] = {1.0, 1.0, 1.0};
static const double dark[3] = {0.05, 0.05, 0.08};

bo_status pov__gen_flush(gen_ctx *g, const char *declare, const pov__texture *tex,
                         const char *modifiers, bo_error *err) {
    if (g->m.failed) {
        return bo_error_set(err, BO_ERR_NOMEM,
                            "generate: cannot allocate the mesh (%u triangles "
                            "so far)",
                            g->m.n_triangles);
    }
    if (declare) {
        (void)fprintf(g->f, "#declare %s =\n", declare);
    }
    pov__mesh2 m2 = pov__gen_mesh2(&g->m);
    pov__write_mesh2(g->f, &m2, tex, modifiers);
    pov__gen_mesh_release(&g->m);
    return BO_OK;
}

void pov__gen_octahedron(pov__gen_mesh *m, const double centre[3], double r) {
    static const double corners[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                         {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
    static const uint32_t faces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                         {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    uint32_t base = m->n_vertices;
    for (int v = 0; v < 6; ++v) {
        (void)pov__gen_vertex(m, centre[0] + r * corners[v][0], centre[1] + r * corners[v][1],
                              centre[2] + r * corners[v][2]);
    }
    for (int t = 0; t < 8; ++t) {
        pov__gen_triangle(m, base + faces[t][0], base + faces[t][1], base + faces[t][2]);
    }
}

pov__texture pov__gen_random_texture(pov__rng *rng) {
    pov__texture t;
    memset(&t, 0, sizeof t);
    for (int k = 0; k < 3; ++k) {
        t.pigment[k] = pov__rng_range(rng, 0.15, 0.95);
    }
    t.ambient = pov__rng_range(rng, 0.0, 0.3);
    t.diffuse = pov__rng_range(rng, 0.3, 0.9);
    if (pov__rng_unit(rng) < 0.4) {
        t.phong = pov__rng_range(rng, 0.1, 1.0);
    }
    if (pov__rng_unit(rng) < 0.3) {
        t.specular = pov__rng_range(rng, 0.1, 0.8);
    }
    if (pov__rng_unit(rng) < 0.3) {
        t.brilliance = pov__rng_range(rng, 0.5, 4.0);
    }
    return t;
}

static void perpendicular(pov__rng *rng, const double u[3], double w[3]) {
    double len = 0.0;
    do {
        pov__rng_direction(rng, w);
        double d = w[0] * u[0] + w[1] * u[1] + w[2] * u[2];
        for (int k = 0; k < 3; ++k) {
            w[k] -= d * u[k];
        }
        len = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    } while (len < 0.1);
    for (int k = 0; k < 3; ++k) {
        w[k] /= len;
    }
}

static uint32_t vertex_at(gen_ctx *g, const double p[3]) {
    return pov__gen_vertex(&g->m, p[0], p[1], p[2]);
}

static bo_status gen_room(gen_ctx *g, bo_error *err) {
    const double cam[3] = {0.0, 0.6, -3.5}, at[3] = {0.0, 0.0, 0.0}, light[3] = {2.5, 6.0, -4.0};
    pov__write_camera_look_at(g->f, cam, at, 45.0, 640, 480);
    pov__write_light(g->f, light, white);
    pov__write_background(g->f, dark);
    const double lo[3] = {-5000.0, -1.25, -5000.0}, hi[3] = {5000.0, 5000.0, 5000.0};
    pov__gen_box(&g->m, lo, hi);
    pov__texture walls = {{0.7, 0.7, 0.6}, 0.1, 0.6, 0.0, 0.0, 0.0};
    bo_status st = pov__gen_flush(g, NULL, &walls, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    pov__gen_sphere(&g->m, at, 1.0, 0.08, pov__rng_range(&g->rng, 0.0, 2.0 * PI), g->size);
    pov__texture object = {{0.9, 0.4, 0.2}, 0.1, 0.7, 0.3, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &object, NULL, err);
}

/* The far scene around o (|o| is the distance from the origin). */
static bo_status far_at(gen_ctx *g, const double o[3], bo_error *err) {
    uint32_t n = g->size;
    double half = 0.125 * n, d = 1.2 * half + 3.0;
    const double cam[3] = {o[0] - 0.3 * d, o[1] + 0.6 * d, o[2] - d};
    const double light[3] = {o[0] - 20.0, o[1] + 40.0, o[2] - 30.0};
    pov__write_camera_look_at(g->f, cam, o, 50.0, 640, 480);
    pov__write_light(g->f, light, white);
    pov__write_background(g->f, dark);
    double p1 = pov__rng_range(&g->rng, 0.0, 2.0 * PI), p2 = pov__rng_range(&g->rng, 0.0, 2.0 * PI);
    for (uint32_t j = 0; j <= n; ++j) {
        for (uint32_t i = 0; i <= n; ++i) {
            double x = -half + 0.25 * i, z = -half + 0.25 * j;
            double y =
                0.6 * sin(0.9 * x + p1) * cos(0.7 * z + p2) + pov__rng_range(&g->rng, -0.02, 0.02);
            /* Rounded to float (steps of 1/128 at 1e5, 1/16 at 1e6): the point. */
            (void)pov__gen_vertex(&g->m, o[0] + x, o[1] + y, o[2] + z);
        }
    }
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t a = j * (n + 1) + i;
            pov__gen_quad(&g->m, a, a + 1, a + n + 2, a + n + 1);
        }
    }
    pov__texture ground = {{0.4, 0.6, 0.3}, 0.1, 0.7, 0.0, 0.0, 0.0};
    bo_status st = pov__gen_flush(g, NULL, &ground, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    /* An octahedron declared once and placed four times by translation (the transform
     * is applied in double, the result rounded to float). */
    const double zero[3] = {0.0, 0.0, 0.0};
    pov__gen_octahedron(&g->m, zero, 1.0);
    pov__texture gem = {{0.9, 0.9, 0.95}, 0.1, 0.6, 0.5, 0.0, 0.0};
    st = pov__gen_flush(g, "Octa", &gem, NULL, err);
    for (int k = 0; st == BO_OK && k < 4; ++k) {
        double dx = (k & 1) ? 1.5 : -1.5, dz = (k & 2) ? 1.5 : -1.5;
        (void)fprintf(g->f, "object { Octa scale 0.5 translate ");
        const double at[3] = {o[0] + dx, o[1] + 1.2, o[2] + dz};
        pov__write_vector(g->f, at);
        (void)fprintf(g->f, " }\n");
    }
    return st;
}

static bo_status gen_far(gen_ctx *g, bo_error *err) {
    const double o[3] = {60000.0, 0.0, 80000.0}; /* |o| = 1e5 */
    return far_at(g, o, err);
}

static bo_status gen_far6(gen_ctx *g, bo_error *err) {
    const double o[3] = {600000.0, 0.0, 800000.0}; /* |o| = 1e6 */
    return far_at(g, o, err);
}

static bo_status gen_slivers(gen_ctx *g, bo_error *err) {
    const double cam[3] = {0.0, 3.0, -16.0}, at[3] = {0.0, 0.0, 0.0};
    const double light[3] = {-8.0, 15.0, -12.0};
    pov__write_camera_look_at(g->f, cam, at, 50.0, 640, 480);
    pov__write_light(g->f, light, white);
    pov__write_background(g->f, dark);
    for (uint32_t t = 0; t < g->size; ++t) {
        double c[3], u[3], w[3];
        for (int k = 0; k < 3; ++k) {
            c[k] = pov__rng_range(&g->rng, -4.0, 4.0);
        }
        pov__rng_direction(&g->rng, u);
        perpendicular(&g->rng, u, w);
        double len = pov__rng_range(&g->rng, 0.5, 2.0), h = 1e-5 * len; /* aspect 1e-5 */
        double a[3], b[3], apex[3];
        for (int k = 0; k < 3; ++k) {
            a[k] = c[k] - 0.5 * len * u[k];
            b[k] = c[k] + 0.5 * len * u[k];
            apex[k] = c[k] + h * w[k];
        }
        pov__gen_triangle(&g->m, vertex_at(g, a), vertex_at(g, b), vertex_at(g, apex));
    }
    pov__texture tex = {{0.8, 0.8, 0.7}, 0.1, 0.7, 0.0, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &tex, NULL, err);
}

static bo_status gen_coplanar(gen_ctx *g, bo_error *err) {
    const double cam[3] = {0.0, 3.5, -4.5}, at[3] = {0.0, 0.0, 0.0}, light[3] = {1.0, 6.0, -2.0};
    pov__write_camera_look_at(g->f, cam, at, 55.0, 640, 480);
    pov__write_light(g->f, light, white);
    pov__write_background(g->f, dark);
    double p[3][3] = {{0}};
    for (uint32_t t = 0; t < g->size; ++t) {
        if (t % 4 != 3) { /* every fourth repeats the one before, exactly */
            for (int c = 0; c < 3; ++c) {
                p[c][0] = pov__rng_range(&g->rng, -2.0, 2.0);
                p[c][1] = 0.0;
                p[c][2] = pov__rng_range(&g->rng, -2.0, 2.0);
            }
        }
        pov__gen_triangle(&g->m, vertex_at(g, p[0]), vertex_at(g, p[1]), vertex_at(g, p[2]));
    }
    pov__texture tex = {{0.3, 0.5, 0.9}, 0.1, 0.7, 0.0, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &tex, NULL, err);
}

static bo_status gen_hairball(gen_ctx *g, bo_error *err) {
    const double cam[3] = {0.0, 0.5, -3.2}, at[3] = {0.0, 0.0, 0.0}, light[3] = {-3.0, 5.0, -4.0};
    pov__write_camera_look_at(g->f, cam, at, 50.0, 640, 480);
    pov__write_light(g->f, light, white);
    pov__write_background(g->f, dark);
    for (uint32_t t = 0; t < g->size; ++t) {
        double start[3], d[3], w[3];
        pov__rng_direction(&g->rng, start);
        double r = cbrt(pov__rng_unit(&g->rng)); /* uniform in the ball */
        pov__rng_direction(&g->rng, d);
        perpendicular(&g->rng, d, w);
        double len = pov__rng_range(&g->rng, 0.3, 1.0);
        double a[3], b[3], c[3];
        for (int k = 0; k < 3; ++k) {
            a[k] = r * start[k];
            b[k] = a[k] + len * d[k];
            c[k] = a[k] + 0.5 * len * d[k] + 2e-3 * w[k];
        }
        pov__gen_triangle(&g->m, vertex_at(g, a), vertex_at(g, b), vertex_at(g, c));
    }
    pov__texture tex = {{0.6, 0.45, 0.3}, 0.1, 0.7, 0.0, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &tex, NULL, err);
}

/* One corridor wall segment: the quad through four corners given as x, y, z triples. */
static void wall(gen_ctx *g, const double q[4][3]) {
    pov__gen_quad(&g->m, vertex_at(g, q[0]), vertex_at(g, q[1]), vertex_at(g, q[2]),
                  vertex_at(g, q[3]));
}

static bo_status gen_axis(gen_ctx *g, bo_error *err) {
    uint32_t n = g->size;
    /* The camera looks straight down +z with no look_at: direction, up and right are
     * the axes themselves. */
    (void)fputs("camera {\n  perspective\n  location <0, 0, 0.25>\n  direction <0, 0, 1>\n"
                "  up <0, 1, 0>\n  right x*4/3\n}\n",
                g->f);
    const double light[3] = {0.0, 0.0, (double)n};
    pov__write_light(g->f, light, white);
    pov__write_background(g->f, dark);
    for (uint32_t k = 0; k < n; ++k) {
        double z0 = 2.0 * k, z1 = z0 + 2.0;
        const double floor_q[4][3] = {{-1, -1, z0}, {1, -1, z0}, {1, -1, z1}, {-1, -1, z1}};
        const double ceil_q[4][3] = {{-1, 1, z0}, {-1, 1, z1}, {1, 1, z1}, {1, 1, z0}};
        const double left_q[4][3] = {{-1, -1, z0}, {-1, -1, z1}, {-1, 1, z1}, {-1, 1, z0}};
        const double right_q[4][3] = {{1, -1, z0}, {1, 1, z0}, {1, 1, z1}, {1, -1, z1}};
        wall(g, floor_q);
        wall(g, ceil_q);
        wall(g, left_q);
        wall(g, right_q);
    }
    pov__texture walls = {{0.8, 0.8, 0.8}, 0.1, 0.6, 0.0, 0.0, 0.0};
    bo_status st = pov__gen_flush(g, NULL, &walls, NULL, err);
    if (st != BO_OK) {
        return st;
    }
    for (uint32_t k = 0; k < n; ++k) {
        double x = (k % 2) ? 0.55 : -0.55, z = 2.0 * k + 1.0;
        const double lo[3] = {x - 0.3, -1.0, z - 0.3}, hi[3] = {x + 0.3, -0.4, z + 0.3};
        pov__gen_box(&g->m, lo, hi);
    }
    pov__texture boxes = {{0.9, 0.2, 0.2}, 0.1, 0.7, 0.0, 0.0, 0.0};
    return pov__gen_flush(g, NULL, &boxes, NULL, err);
}

/* Sizes keep every scene under about 16 million triangles. */
static const gen_kind_row kinds[POV_GEN_COUNT] = {
    [POV_GEN_ROOM] = {"room", 3, 2048, 48, gen_room},
    [POV_GEN_FAR] = {"far", 1, 2048, 64, gen_far},
    [POV_GEN_SLIVERS] = {"slivers", 1, 16000000, 10000, gen_slivers},
    [POV_GEN_COPLANAR] = {"coplanar", 1, 16000000, 2000, gen_coplanar},
    [POV_GEN_HAIRBALL] = {"hairball", 1, 16000000, 20000, gen_hairball},
    [POV_GEN_AXIS] = {"axis", 1, 800000, 32, gen_axis},
    [POV_GEN_FAR6] = {"far6", 1, 2048, 64, gen_far6},
    [POV_GEN_CONTACT] = {"contact", 1, 100000, 12, pov__gen_contact},
    [POV_GEN_NEARLIGHT] = {"nearlight", 1, 2048, 16, pov__gen_nearlight},
    [POV_GEN_SHAREDVERT] = {"sharedvert", 2, 48, 24, pov__gen_sharedvert},
    [POV_GEN_SCALEDCLOSE] = {"scaledclose", 1, 2048, 8, pov__gen_scaledclose},
    [POV_GEN_COPLANARCOLOR] = {"coplanarcolor", 1, 100000, 24, pov__gen_coplanarcolor},
    [POV_GEN_SMOOTHNORMALS] = {"smoothnormals", 1, 1024, 12, pov__gen_smoothnormals},
    [POV_GEN_DISTANT] = {"distant", 1, 1024, 2, pov__gen_distant},
    [POV_GEN_DEEPUNION] = {"deepunion", 1, 180, 120, pov__gen_deepunion},
    [POV_GEN_RANDOM] = {"random", 1, 64, 16, pov__gen_random},
};

bool pov__gen_kind_parse(const char *name, pov__gen_kind *out) {
    for (int k = 0; k < POV_GEN_COUNT; ++k) {
        if (strcmp(name, kinds[k].name) == 0) {
            *out = (pov__gen_kind)k;
            return true;
        }
    }
    return false;
}

const char *pov__gen_kind_name(pov__gen_kind kind) {
    return (unsigned)kind < POV_GEN_COUNT ? kinds[kind].name : "?";
}

void pov__gen_size_range(pov__gen_kind kind, uint32_t *min_size, uint32_t *max_size,
                         uint32_t *default_size) {
    *min_size = kinds[kind].min_size;
    *max_size = kinds[kind].max_size;
    *default_size = kinds[kind].default_size;
}

uint64_t pov__gen_triangles(pov__gen_kind kind, uint64_t seed, uint32_t size) {
    uint64_t s = size;
    switch (kind) {
        case POV_GEN_ROOM:
            return 12 + 2 * s * (s - 1);
        case POV_GEN_FAR:
        case POV_GEN_FAR6:
            return 2 * s * s + 32;
        case POV_GEN_AXIS:
            return 20 * s;
        case POV_GEN_CONTACT:
            return 32 + 12 * ((s + 1) / 2) + 8 * (s / 2);
        case POV_GEN_NEARLIGHT:
        case POV_GEN_SCALEDCLOSE:
            return 2 * s * s + 12;
        case POV_GEN_SHAREDVERT:
            return 2 * s * s + 4 * s + 2;
        case POV_GEN_COPLANARCOLOR:
            return 2 * s;
        case POV_GEN_SMOOTHNORMALS:
            return 4 * s * s;
        case POV_GEN_DISTANT:
            return 10 * s * s + 8;
        case POV_GEN_DEEPUNION:
            return 8 * s + 8;
        case POV_GEN_RANDOM:
            return pov__gen_random_triangles(seed, size);
        default:
            return s;
    }
}

bo_status pov__generate(FILE *f, pov__gen_kind kind, uint64_t seed, uint32_t size, bo_error *err) {
    if ((unsigned)kind >= POV_GEN_COUNT) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "generate: unknown kind %d", (int)kind);
    }
    const gen_kind_row *row = &kinds[kind];
    if (size < row->min_size || size > row->max_size) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "generate %s: size %u is not in %u..%u",
                            row->name, size, row->min_size, row->max_size);
    }
    char comment[160];
    (void)snprintf(comment, sizeof comment,
                   "bvhopt generate %s --seed %" PRIu64 " --size %u: %" PRIu64 " triangles",
                   row->name, seed, size, pov__gen_triangles(kind, seed, size));
    pov__write_header(f, comment);
    gen_ctx g;
    memset(&g, 0, sizeof g);
    g.f = f;
    g.seed = seed;
    g.size = size;
    pov__rng_seed(&g.rng, seed);
    pov__gen_mesh_init(&g.m);
    bo_status st = row->run(&g, err);
    pov__gen_mesh_release(&g.m);
    return st;
}
