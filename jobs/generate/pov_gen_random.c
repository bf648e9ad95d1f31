/* random: a mixed scene nobody tuned, for the many-seed fidelity run. The seed first
 * draws a plan (which shapes, their detail, how many instances, the world scale), from
 * which the triangle count follows, then everything else: 1-4 declared meshes (bumpy
 * spheres, boxes, terrains, strands) placed as objects with non-uniform scale, rotation
 * and translation, 1-3 lights (some shadowless, some fading), random finishes, and a
 * camera looking at the content. All within about 1e3 of the origin, times the world
 * scale (1, or for a fifth of the seeds 1e-3 or 1e4). */
#include "pov_gen_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

enum { SHAPE_SPHERE, SHAPE_BOX, SHAPE_TERRAIN, SHAPE_STRANDS, SHAPE_KINDS };

typedef struct shape_plan {
    int kind;
    uint32_t detail; /* sphere segments, terrain cells per side, strand count */
    uint32_t n_instances;
} shape_plan;

typedef struct random_plan {
    uint32_t n_shapes;
    shape_plan shapes[4];
    double world_scale;
} random_plan;

static uint32_t draw_count(pov__rng *rng, uint32_t lo, uint32_t hi) {
    return lo + (uint32_t)(pov__rng_unit(rng) * (hi - lo + 1));
}

static void draw_plan(pov__rng *rng, uint32_t size, random_plan *p) {
    memset(p, 0, sizeof *p);
    p->n_shapes = draw_count(rng, 1, 4);
    for (uint32_t s = 0; s < p->n_shapes; ++s) {
        shape_plan *sp = &p->shapes[s];
        sp->kind = (int)draw_count(rng, 0, SHAPE_KINDS - 1);
        double knob = pov__rng_range(rng, 0.5, 1.5) * size;
        sp->detail = sp->kind == SHAPE_SPHERE    ? 3 + (uint32_t)knob
                     : sp->kind == SHAPE_TERRAIN ? 1 + (uint32_t)knob
                     : sp->kind == SHAPE_STRANDS ? 1 + (uint32_t)(10.0 * knob)
                                                 : 1;
        sp->n_instances = draw_count(rng, 1, 3);
    }
    double u = pov__rng_unit(rng);
    p->world_scale = u < 0.1 ? 1e-3 : u < 0.2 ? 1e4 : 1.0;
}

static uint64_t shape_triangles(const shape_plan *sp) {
    uint64_t d = sp->detail;
    switch (sp->kind) {
        case SHAPE_SPHERE:
            return 2 * d * (d - 1);
        case SHAPE_TERRAIN:
            return 2 * d * d;
        case SHAPE_STRANDS:
            return d;
        default:
            return 12;
    }
}

uint64_t pov__gen_random_triangles(uint64_t seed, uint32_t size) {
    pov__rng rng;
    pov__rng_seed(&rng, seed);
    random_plan p;
    draw_plan(&rng, size, &p);
    uint64_t total = 0;
    for (uint32_t s = 0; s < p.n_shapes; ++s) {
        total += shape_triangles(&p.shapes[s]) * p.shapes[s].n_instances;
    }
    return total;
}

/* The shape in its own space, within the cube [-1, 1]^3. */
static void build_shape(pov__gen_ctx *g, const shape_plan *sp) {
    pov__rng *r = &g->rng;
    const double zero[3] = {0.0, 0.0, 0.0};
    if (sp->kind == SHAPE_SPHERE) {
        double bump = pov__rng_range(r, 0.0, 0.15), phase = pov__rng_range(r, 0.0, 6.0);
        pov__gen_sphere(&g->m, zero, 1.0 / (1.0 + bump), bump, phase, sp->detail);
    } else if (sp->kind == SHAPE_BOX) {
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
            lo[k] = pov__rng_range(r, -1.0, -0.2);
            hi[k] = pov__rng_range(r, 0.2, 1.0);
        }
        pov__gen_box(&g->m, lo, hi);
    } else if (sp->kind == SHAPE_TERRAIN) {
        uint32_t n = sp->detail;
        double f1 = pov__rng_range(r, 1.0, 6.0), f2 = pov__rng_range(r, 1.0, 6.0);
        for (uint32_t j = 0; j <= n; ++j) {
            for (uint32_t i = 0; i <= n; ++i) {
                double x = -1.0 + 2.0 * i / n, z = -1.0 + 2.0 * j / n;
                double y = 0.3 * sin(f1 * x) * cos(f2 * z) + pov__rng_range(r, -0.05, 0.05);
                (void)pov__gen_vertex(&g->m, x, y, z);
            }
        }
        for (uint32_t j = 0; j < n; ++j) {
            for (uint32_t i = 0; i < n; ++i) {
                uint32_t a = j * (n + 1) + i;
                pov__gen_quad(&g->m, a, a + n + 1, a + n + 2, a + 1);
            }
        }
    } else {
        for (uint32_t t = 0; t < sp->detail; ++t) {
            double a[3], d[3], w[3];
            pov__rng_direction(r, a);
            pov__rng_direction(r, d);
            pov__rng_direction(r, w);
            double len = pov__rng_range(r, 0.2, 0.8), width = pov__rng_range(r, 1e-3, 2e-2);
            double p0[3], p1[3], p2[3];
            for (int k = 0; k < 3; ++k) {
                p0[k] = 0.5 * a[k];
                p1[k] = p0[k] + len * d[k];
                p2[k] = p0[k] + 0.5 * len * d[k] + width * w[k];
            }
            pov__gen_triangle(&g->m, pov__gen_vertex(&g->m, p0[0], p0[1], p0[2]),
                              pov__gen_vertex(&g->m, p1[0], p1[1], p1[2]),
                              pov__gen_vertex(&g->m, p2[0], p2[1], p2[2]));
        }
    }
}

static void write_instance(pov__gen_ctx *g, uint32_t s, const double centre[3], double w) {
    pov__rng *r = &g->rng;
    double scale[3], turn[3], at[3];
    for (int k = 0; k < 3; ++k) {
        scale[k] = pov__rng_range(r, 0.3, 2.0) * w;
    }
    for (int k = 0; k < 3; ++k) {
        turn[k] = pov__rng_range(r, -180.0, 180.0);
    }
    for (int k = 0; k < 3; ++k) {
        at[k] = centre[k] + pov__rng_range(r, -3.0, 3.0) * w;
    }
    (void)fprintf(g->f, "object { Shape%u scale ", s);
    pov__write_vector(g->f, scale);
    (void)fputs(" rotate ", g->f);
    pov__write_vector(g->f, turn);
    (void)fputs(" translate ", g->f);
    pov__write_vector(g->f, at);
    (void)fputc('\n', g->f);
    if (pov__rng_unit(r) < 0.5) {
        pov__texture tex = pov__gen_random_texture(r);
        pov__write_texture(g->f, &tex, 2);
    }
    (void)fputs("}\n", g->f);
}

static void write_view(pov__gen_ctx *g, const double centre[3], double w, uint32_t n_lights) {
    pov__rng *r = &g->rng;
    double d[3], cam[3], at[3];
    pov__rng_direction(r, d);
    d[1] = fabs(d[1]) + 0.1;
    double dist = pov__rng_range(r, 6.0, 12.0) * w;
    for (int k = 0; k < 3; ++k) {
        cam[k] = centre[k] + dist * d[k];
    }
    for (int k = 0; k < 3; ++k) {
        at[k] = centre[k] + pov__rng_range(r, -0.5, 0.5) * w;
    }
    pov__write_camera_look_at(g->f, cam, at, pov__rng_range(r, 35.0, 70.0), 640, 480);
    for (uint32_t i = 0; i < n_lights; ++i) {
        pov__light l;
        memset(&l, 0, sizeof l);
        double ld[3];
        pov__rng_direction(r, ld);
        ld[1] = fabs(ld[1]);
        double ldist = pov__rng_range(r, 5.0, 20.0) * w;
        for (int k = 0; k < 3; ++k) {
            l.position[k] = centre[k] + ldist * ld[k];
        }
        for (int k = 0; k < 3; ++k) {
            l.colour[k] = pov__rng_range(r, 0.4, 1.0);
        }
        l.shadowless = pov__rng_unit(r) < 0.25;
        if (pov__rng_unit(r) < 0.3) {
            l.fade_distance = pov__rng_range(r, 2.0, 10.0) * w;
            l.fade_power = pov__rng_unit(r) < 0.5 ? 1.0 : 2.0;
        }
        pov__write_light_source(g->f, &l);
    }
    double bg[3];
    for (int k = 0; k < 3; ++k) {
        bg[k] = pov__rng_range(r, 0.0, 0.2);
    }
    pov__write_background(g->f, bg);
}

bo_status pov__gen_random(pov__gen_ctx *g, bo_error *err) {
    random_plan plan;
    draw_plan(&g->rng, g->size, &plan);
    double w = plan.world_scale, centre[3];
    for (int k = 0; k < 3; ++k) {
        centre[k] = pov__rng_range(&g->rng, -500.0, 500.0) * w;
    }
    write_view(g, centre, w, draw_count(&g->rng, 1, 3));
    bo_status st = BO_OK;
    for (uint32_t s = 0; st == BO_OK && s < plan.n_shapes; ++s) {
        build_shape(g, &plan.shapes[s]);
        char name[32];
        (void)snprintf(name, sizeof name, "Shape%u", s);
        pov__texture tex = pov__gen_random_texture(&g->rng);
        st = pov__gen_flush(g, name, &tex, NULL, err);
    }
    for (uint32_t s = 0; st == BO_OK && s < plan.n_shapes; ++s) {
        for (uint32_t i = 0; i < plan.shapes[s].n_instances; ++i) {
            write_instance(g, s, centre, w);
        }
    }
    return st;
}
