/* Packet traversal (raycast_packet.h): every ray's hit, bit for bit (t, u, v, prim_idx),
 * and every occluded flag equal to the single-ray queries', for packets of 1 to 8 rays,
 * coherent (tile rows of a pinhole camera, shadow rays towards one light) and not
 * (random directions, rays that cannot hit mixed in), for each node width and
 * instruction-set cap; keyed and custom-test queries, double-precision origins, deep
 * trees (a heap stack) and batches on several threads. White-box only for the deep tree
 * (bvh_internal.h builds it by hand). */
#include "bvh_internal.h"
#include "caterpillar.h"
#include "check.h"
#include "core/build.h"
#include "core/collapse.h"
#include "core/raycast.h"
#include "core/raycast_packet.h"
#include "soup.h"

#include <float.h>

/* ---- configurations and trees ----------------------------------------------------- */

static uint32_t g_width = 8;
static ray_isa g_isa = RAY_ISA_AUTO;

static bvh_tree *build(const mesh *m, bvh_builder b, bool collapse) {
    bvh_build_config cfg;
    bvh_build_config_defaults(&cfg);
    cfg.builder = b;
    bvh_tree *t = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(bvh_build_mesh(m, &cfg, &t, &err), &err);
    if (t && collapse) {
        CHECK_OK(bvh_collapse(t, NULL, &err), &err);
    }
    return t;
}

static ray_bvh *flatten(const bvh_tree *t, const mesh *m) {
    ray_bvh_config cfg;
    ray_bvh_config_defaults(&cfg);
    cfg.width = g_width;
    cfg.isa = g_isa;
    ray_bvh *rb = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(ray_bvh_create(t, m, &cfg, &rb, &err), &err);
    return rb;
}

/* ---- comparison with the single-ray queries --------------------------------------- */

static bool same_hit(const ray_hit *a, const ray_hit *b) {
    return a->prim_idx == b->prim_idx && memcmp(&a->t, &b->t, sizeof a->t) == 0 &&
           memcmp(&a->u, &b->u, sizeof a->u) == 0 && memcmp(&a->v, &b->v, sizeof a->v) == 0;
}

static ray_precise to_precise(const ray *r) {
    ray_precise p;
    for (int k = 0; k < 3; ++k) {
        p.org[k] = (double)r->org[k];
        p.dir[k] = r->dir[k];
    }
    p.tmin = r->tmin;
    p.tmax = r->tmax;
    return p;
}

static bool counters_equal(const ray_counters *a, const ray_counters *b) {
    return a->node_visits == b->node_visits && a->tri_tests == b->tri_tests;
}

/* ray_bvh_intersect_packet against ray_bvh_intersect_query for packet sizes 1..8 (the
 * rays cut into consecutive packets of that size). A one-ray packet walks the tree
 * exactly as the single ray does, so its counters must match too. Returns the hits. */
static int check_query(const char *what, const ray_bvh *rb, const ray_precise *rays, size_t n,
                       const ray_query *q) {
    ray_hit *ref = malloc(sizeof *ref * n);
    ray_hit *got = malloc(sizeof *got * n);
    ray_counters c_ref = {0, 0};
    int hits = 0;
    for (size_t i = 0; i < n; ++i) {
        hits += ray_bvh_intersect_query(rb, &rays[i], q, &ref[i], &c_ref);
    }
    for (uint32_t size = 1; size <= RAY_PACKET_SIZE; ++size) {
        ray_counters c = {0, 0};
        memset(got, 0xa5, sizeof *got * n); /* every field must be written */
        for (size_t i = 0; i < n; i += size) {
            uint32_t m = n - i < size ? (uint32_t)(n - i) : size;
            ray_bvh_intersect_packet(rb, &rays[i], m, q, &got[i], &c);
        }
        int bad = 0;
        for (size_t i = 0; i < n; ++i) {
            if (!same_hit(&got[i], &ref[i]) && bad++ < 3) {
                fprintf(stderr,
                        "  %s (width %u, packets of %u) ray %zu: got %u t=%a u=%a, "
                        "want %u t=%a u=%a\n",
                        what, g_width, size, i, got[i].prim_idx, (double)got[i].t,
                        (double)got[i].u, ref[i].prim_idx, (double)ref[i].t, (double)ref[i].u);
            }
        }
        CHECK_EQ(bad, 0);
        if (size == 1 && g_width != 2 && !counters_equal(&c, &c_ref)) {
            fprintf(stderr, "  %s (width %u): one-ray packets visit %llu nodes and test %llu "
                            "triangles, single rays %llu and %llu\n",
                    what, g_width, (unsigned long long)c.node_visits,
                    (unsigned long long)c.tri_tests, (unsigned long long)c_ref.node_visits,
                    (unsigned long long)c_ref.tri_tests);
            CHECK(false);
        }
    }
    free(got);
    free(ref);
    return hits;
}

/* Float rays: the packet closest hit against ray_bvh_intersect (a float origin is
 * exact as a double, so the precise query must give the plain hit), the packet any hit
 * against ray_bvh_occluded, for packet sizes 1..8. Returns the hits. */
static int check_rays(const char *what, const ray_bvh *rb, const ray *rays, size_t n) {
    ray_precise *rp = malloc(sizeof *rp * n);
    ray_hit *plain = malloc(sizeof *plain * n);
    uint8_t *occ_ref = malloc(n), *occ = malloc(n);
    ray_counters c_ref = {0, 0};
    int bad_plain = 0;
    for (size_t i = 0; i < n; ++i) {
        rp[i] = to_precise(&rays[i]);
        ray_hit h;
        (void)ray_bvh_intersect(rb, &rays[i], &plain[i], NULL);
        (void)ray_bvh_intersect_precise(rb, &rp[i], &h, NULL);
        bad_plain += !same_hit(&h, &plain[i]);
        occ_ref[i] = ray_bvh_occluded(rb, &rays[i], &c_ref) ? 1 : 0;
    }
    CHECK_EQ(bad_plain, 0); /* the premise of comparing packets with both */
    int hits = check_query(what, rb, rp, n, NULL);
    for (uint32_t size = 1; size <= RAY_PACKET_SIZE; ++size) {
        ray_counters c = {0, 0};
        memset(occ, 0xa5, n);
        for (size_t i = 0; i < n; i += size) {
            uint32_t m = n - i < size ? (uint32_t)(n - i) : size;
            ray_bvh_occluded_packet(rb, &rays[i], m, &occ[i], &c);
        }
        int bad = 0;
        for (size_t i = 0; i < n; ++i) {
            if (occ[i] != occ_ref[i] && bad++ < 3) {
                fprintf(stderr, "  %s (width %u, packets of %u) ray %zu: occluded %u, want %u\n",
                        what, g_width, size, i, occ[i], occ_ref[i]);
            }
        }
        CHECK_EQ(bad, 0);
        /* Width 8 pushes in the single-ray kernel's slot order; width 4's single-ray
         * kernel pops the last slot first, the packet the first. */
        if (size == 1 && g_width == 8) {
            CHECK(counters_equal(&c, &c_ref));
        }
    }
    /* One call for all the rays: packets of eight. */
    ray_hit *all = malloc(sizeof *all * n);
    ray_bvh_intersect_packet(rb, rp, (uint32_t)n, NULL, all, NULL);
    ray_bvh_occluded_packet(rb, rays, (uint32_t)n, occ, NULL);
    int bad = 0;
    for (size_t i = 0; i < n; ++i) {
        bad += !same_hit(&all[i], &plain[i]) || occ[i] != occ_ref[i];
    }
    CHECK_EQ(bad, 0);
    free(all);
    free(occ);
    free(occ_ref);
    free(plain);
    free(rp);
    return hits;
}

/* ---- rays ---------------------------------------------------------------------------- */

static void normalize3(double d[3]) {
    double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; ++k) {
        d[k] /= l;
    }
}

static ray make_ray(const double o[3], const double d[3]) {
    ray r;
    for (int k = 0; k < 3; ++k) {
        r.org[k] = (float)o[k];
        r.dir[k] = (float)d[k];
    }
    r.tmin = 0.0f;
    r.tmax = INFINITY;
    return r;
}

/* A pinhole camera at eye looking at `at`, w x h pixels (multiples of 8) in 8x8 tiles,
 * pixels row by row inside a tile: eight consecutive rays are one tile row. */
static void camera_rays(const double eye[3], const double at[3], double fov_deg, uint32_t w,
                        uint32_t h, ray *out) {
    double d[3] = {at[0] - eye[0], at[1] - eye[1], at[2] - eye[2]}, up[3] = {0.0, 1.0, 0.0};
    normalize3(d);
    if (fabs(d[1]) > 0.99) {
        up[1] = 0.0;
        up[2] = 1.0;
    }
    double u[3] = {d[1] * up[2] - d[2] * up[1], d[2] * up[0] - d[0] * up[2],
                   d[0] * up[1] - d[1] * up[0]};
    normalize3(u);
    double v[3] = {u[1] * d[2] - u[2] * d[1], u[2] * d[0] - u[0] * d[2], u[0] * d[1] - u[1] * d[0]};
    double tx = tan(0.5 * fov_deg * 3.14159265358979323846 / 180.0), ty = tx * h / w;
    size_t n = 0;
    for (uint32_t y0 = 0; y0 < h; y0 += 8) {
        for (uint32_t x0 = 0; x0 < w; x0 += 8) {
            for (uint32_t j = y0; j < y0 + 8; ++j) {
                for (uint32_t i = x0; i < x0 + 8; ++i) {
                    double x = (2.0 * (i + 0.5) / w - 1.0) * tx;
                    double y = (1.0 - 2.0 * (j + 0.5) / h) * ty;
                    double dir[3];
                    for (int k = 0; k < 3; ++k) {
                        dir[k] = d[k] + x * u[k] + y * v[k];
                    }
                    normalize3(dir);
                    out[n++] = make_ray(eye, dir);
                }
            }
        }
    }
}

/* One shadow ray per hit of primary (in order), towards light, window
 * [1e-3, dist - 1e-3] in double-precision origins (ray_precise) and their float
 * rounding (ray). Returns the count. */
static size_t shadow_rays(const ray_bvh *rb, const ray *primary, size_t n, const double light[3],
                          ray *out, ray_precise *out_p) {
    size_t m = 0;
    for (size_t i = 0; i < n; ++i) {
        ray_hit h;
        if (!ray_bvh_intersect(rb, &primary[i], &h, NULL)) {
            continue;
        }
        double p[3], l[3];
        for (int k = 0; k < 3; ++k) {
            p[k] = (double)primary[i].org[k] + (double)h.t * (double)primary[i].dir[k];
            l[k] = light[k] - p[k];
        }
        double dist = sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
        if (!(dist > 2e-3)) {
            continue;
        }
        normalize3(l);
        out[m] = make_ray(p, l);
        out[m].tmin = 1e-3f;
        out[m].tmax = (float)(dist - 1e-3);
        out_p[m] = to_precise(&out[m]);
        for (int k = 0; k < 3; ++k) {
            out_p[m].org[k] = p[k];
        }
        ++m;
    }
    return m;
}

/* Random origins around box b (20% beyond each side) and random directions; every
 * fourth ray axis-parallel, with +-0 in its other components. */
static void random_rays(const aabb *b, uint64_t seed, size_t n, ray *out) {
    uint64_t s = seed;
    for (size_t i = 0; i < n; ++i) {
        double o[3], d[3];
        for (int k = 0; k < 3; ++k) {
            double ext = (double)b->max[k] - (double)b->min[k];
            o[k] = (double)b->min[k] + (bo_test_rand01(&s) * 1.4 - 0.2) * ext;
            d[k] = bo_test_rand01(&s) * 2 - 1;
        }
        if (i % 4 == 3) {
            int a = (int)(bo_test_rand_u64(&s) % 3);
            for (int k = 0; k < 3; ++k) {
                d[k] = (bo_test_rand_u64(&s) & 1) ? -0.0 : 0.0;
            }
            d[a] = (bo_test_rand_u64(&s) & 1) ? -1.0 : 1.0;
        } else {
            normalize3(d);
        }
        out[i] = make_ray(o, d);
    }
}

/* Spoils about a third of a coherent set, at random, so that packets mix live and dead
 * lanes, per-ray windows around each ray's own single-ray hit, and mixed signs. */
static void mix_in_specials(const ray_bvh *rb, ray *rays, size_t n, uint64_t seed) {
    uint64_t s = seed;
    for (size_t i = 0; i < n; ++i) {
        if (bo_test_rand_u64(&s) % 3 != 0) {
            continue;
        }
        ray *r = &rays[i];
        ray_hit h;
        bool hit = ray_bvh_intersect(rb, r, &h, NULL);
        switch (bo_test_rand_u64(&s) % 12) {
            case 0: /* zero direction */
                r->dir[0] = r->dir[1] = r->dir[2] = 0.0f;
                break;
            case 1: /* NaN direction */
                r->dir[bo_test_rand_u64(&s) % 3] = NAN;
                break;
            case 2: /* infinite origin */
                r->org[bo_test_rand_u64(&s) % 3] = -INFINITY;
                break;
            case 3: /* NaN window */
                if (bo_test_rand_u64(&s) & 1) {
                    r->tmin = NAN;
                } else {
                    r->tmax = NAN;
                }
                break;
            case 4: /* empty window */
                r->tmin = 5.0f;
                r->tmax = 4.0f;
                break;
            case 5: /* the window is the hit's t alone */
                if (hit) {
                    r->tmin = r->tmax = h.t;
                }
                break;
            case 6: /* the window ends just before the hit: the next one, or none */
                if (hit) {
                    r->tmax = nextafterf(h.t, 0.0f);
                }
                break;
            case 7: /* the window starts just after the hit */
                if (hit) {
                    r->tmin = nextafterf(h.t, INFINITY);
                }
                break;
            case 8: /* negative tmin (counts as 0), zero tmax */
                r->tmin = -3.0f;
                if (bo_test_rand_u64(&s) & 1) {
                    r->tmax = 0.0f;
                }
                break;
            case 9: /* a random window */
                if (hit) {
                    float a = (float)(bo_test_rand01(&s) * 1.5 * (double)h.t);
                    float b = (float)(bo_test_rand01(&s) * 1.5 * (double)h.t);
                    r->tmin = a < b ? a : b;
                    r->tmax = a < b ? b : a;
                }
                break;
            case 10: /* a tiny direction: 1/dir overflows to infinity, which makes the
                      * single-ray result depend on its visiting order (the packet
                      * traces such rays alone) */
                for (int k = 0; k < 3; ++k) {
                    r->dir[k] *= 1e-39f;
                }
                break;
            default: /* a reversed direction: the packet's signs are mixed */
                for (int k = 0; k < 3; ++k) {
                    r->dir[k] = -r->dir[k];
                }
                break;
        }
    }
}

/* ---- scenes -------------------------------------------------------------------------- */

/* Camera rays from inside and outside the scene's box, shadow rays from their hits to a
 * light, random rays, and each set spoiled; on two trees (SAH with collapsed leaves, and
 * median with one triangle per leaf). */
static void check_scene(const char *name, const mesh *m, uint64_t seed) {
    aabb b = mesh_bounds(m);
    double c[3], ext[3];
    for (int k = 0; k < 3; ++k) {
        c[k] = 0.5 * (double)b.min[k] + 0.5 * (double)b.max[k];
        ext[k] = (double)b.max[k] - (double)b.min[k];
        if (ext[k] == 0.0) {
            ext[k] = fmax(fmax(ext[0], ext[1]), ext[2]);
        }
    }
    const uint32_t w = 32, h = 24;
    size_t n_cam = (size_t)w * h, n_rand = 600;
    ray *cam = malloc(sizeof *cam * 2 * n_cam);
    ray *sh = malloc(sizeof *sh * 2 * n_cam);
    ray_precise *sh_p = malloc(sizeof *sh_p * 2 * n_cam);
    ray *rnd = malloc(sizeof *rnd * n_rand);
    double inside[3] = {c[0] + 0.05 * ext[0], c[1] + 0.1 * ext[1], c[2] - 0.07 * ext[2]};
    double outside[3] = {c[0] - 1.3 * ext[0], c[1] + 0.6 * ext[1], c[2] + 1.1 * ext[2]};
    double look[3] = {c[0] + 0.4 * ext[0], c[1] - 0.2 * ext[1], c[2] + 0.3 * ext[2]};
    double light[3] = {c[0] + 0.1 * ext[0], c[1] + 0.3 * ext[1], c[2] + 0.05 * ext[2]};
    camera_rays(inside, look, 70.0, w, h, cam);
    camera_rays(outside, c, 40.0, w, h, cam + n_cam);
    random_rays(&b, seed, n_rand, rnd);
    for (int which = 0; which < 2; ++which) {
        bvh_tree *t = which == 0 ? build(m, BVH_BUILDER_SWEEP, true)
                                 : build(m, BVH_BUILDER_MEDIAN, false);
        ray_bvh *rb = t ? flatten(t, m) : NULL;
        if (!rb) {
            bvh_destroy(t);
            continue;
        }
        char what[96];
        snprintf(what, sizeof what, "%s/%s camera", name, which ? "median" : "sweep");
        int hits = check_rays(what, rb, cam, 2 * n_cam);
        CHECK_GT(hits, (int)n_cam / 4); /* a test that cannot fail is no test */
        size_t n_sh = shadow_rays(rb, cam, 2 * n_cam, light, sh, sh_p);
        snprintf(what, sizeof what, "%s/%s shadow", name, which ? "median" : "sweep");
        (void)check_rays(what, rb, sh, n_sh);
        snprintf(what, sizeof what, "%s/%s shadow (double origins)", name,
                 which ? "median" : "sweep");
        (void)check_query(what, rb, sh_p, n_sh, NULL);
        snprintf(what, sizeof what, "%s/%s random", name, which ? "median" : "sweep");
        CHECK_GT(check_rays(what, rb, rnd, n_rand), 0);
        ray *spoilt = malloc(sizeof *spoilt * 2 * n_cam);
        memcpy(spoilt, cam, sizeof *spoilt * 2 * n_cam);
        mix_in_specials(rb, spoilt, 2 * n_cam, seed + 1);
        snprintf(what, sizeof what, "%s/%s camera, spoilt", name, which ? "median" : "sweep");
        (void)check_rays(what, rb, spoilt, 2 * n_cam);
        memcpy(spoilt, sh, sizeof *spoilt * n_sh);
        mix_in_specials(rb, spoilt, n_sh, seed + 2);
        snprintf(what, sizeof what, "%s/%s shadow, spoilt", name, which ? "median" : "sweep");
        (void)check_rays(what, rb, spoilt, n_sh);
        free(spoilt);
        ray_bvh_destroy(rb);
        bvh_destroy(t);
    }
    free(rnd);
    free(sh_p);
    free(sh);
    free(cam);
}

static void test_random_soups(void) {
    for (uint64_t seed = 1; seed <= 2; ++seed) {
        mesh *m = soup_random(800 * (uint32_t)seed, seed, 20.0, 2.0);
        check_scene("soup", m, seed * 31);
        mesh_destroy(m);
    }
    mesh *stadium = soup_stadium(1500, 4);
    check_scene("stadium", stadium, 7);
    mesh_destroy(stadium);
}

/* An axis-aligned closed room [0,g]^3, each wall a grid of unit quads: camera rays along
 * the axes and the diagonals meet shared edges and vertices exactly. */
static mesh *room(uint32_t g) {
    uint32_t per = (g + 1) * (g + 1), nv = 6 * per, nt = 12 * g * g;
    float *pos = malloc(sizeof(float) * 3 * nv);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * nt);
    uint32_t t = 0;
    for (uint32_t wall = 0; wall < 6; ++wall) {
        uint32_t axis = wall / 2;
        float level = (wall & 1) ? (float)g : 0.0f;
        for (uint32_t y = 0; y <= g; ++y) {
            for (uint32_t x = 0; x <= g; ++x) {
                float *p = pos + 3 * (wall * per + y * (g + 1) + x);
                p[axis] = level;
                p[(axis + 1) % 3] = (float)x;
                p[(axis + 2) % 3] = (float)y;
            }
        }
        for (uint32_t y = 0; y < g; ++y) {
            for (uint32_t x = 0; x < g; ++x) {
                uint32_t a = wall * per + y * (g + 1) + x, b2 = a + 1, c = a + g + 1, d = c + 1;
                uint32_t *q = idx + 3 * t;
                q[0] = a, q[1] = b2, q[2] = d, q[3] = a, q[4] = d, q[5] = c;
                t += 2;
            }
        }
    }
    mesh *m = NULL;
    CHECK_OK(mesh_create(pos, nv, idx, nt, &m, NULL), (bo_error *)NULL);
    free(pos);
    free(idx);
    return m;
}

static void test_grids_and_rooms(void) {
    mesh *g = soup_grid(30, 1.0, 0.0); /* flat, axis-aligned, shared edges */
    check_scene("grid", g, 11);
    /* Rays straight down onto the grid's vertices and edge midpoints, in packets. */
    bvh_tree *t = build(g, BVH_BUILDER_SWEEP, true);
    ray_bvh *rb = flatten(t, g);
    ray *down = malloc(sizeof *down * 61 * 61);
    size_t n = 0;
    for (int y = 0; y <= 60; ++y) {
        for (int x = 0; x <= 60; ++x) {
            double o[3] = {0.5 * x, 0.5 * y, 3.0}, d[3] = {0.0, 0.0, -1.0};
            if ((x + y) % 3 == 1) {
                d[0] = -0.0; /* a negative zero: the slab test's other plane */
            }
            down[n++] = make_ray(o, d);
        }
    }
    CHECK_GT(check_rays("grid, straight down", rb, down, n), (int)n / 2);
    free(down);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(g);
    mesh *r = room(8);
    check_scene("room", r, 13);
    /* From the centre, rays at every vertex, edge midpoint and face centre of a wall. */
    t = build(r, BVH_BUILDER_SWEEP, true);
    rb = flatten(t, r);
    ray *at = malloc(sizeof *at * 6 * 17 * 17);
    n = 0;
    const double ctr[3] = {4.0, 4.0, 4.0};
    for (int wall = 0; wall < 6; ++wall) {
        for (int y = 0; y <= 16; ++y) {
            for (int x = 0; x <= 16; ++x) {
                double p[3], d[3];
                p[wall / 2] = (wall & 1) ? 8.0 : 0.0;
                p[(wall / 2 + 1) % 3] = 0.5 * x;
                p[(wall / 2 + 2) % 3] = 0.5 * y;
                for (int k = 0; k < 3; ++k) {
                    d[k] = p[k] - ctr[k];
                }
                at[n++] = make_ray(ctr, d);
            }
        }
    }
    CHECK_EQ(check_rays("room, at the grid", rb, at, n), (int)n); /* watertight */
    free(at);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(r);
}

static void test_extreme_scales(void) {
    const double scales[2] = {1e-30, 1e30};
    for (int i = 0; i < 2; ++i) {
        mesh *m = soup_scaled(1500, 40 + (uint64_t)i, scales[i]);
        check_scene(i == 0 ? "1e-30" : "1e30", m, 41 + (uint64_t)i);
        mesh_destroy(m);
    }
}

/* Degenerate triangles mixed in (zero area: never hit, not stored) and exact ties (the
 * same triangle many times: the lowest id wins in every lane). */
static void test_degenerate_and_ties(void) {
    mesh *base = soup_random(600, 50, 10.0, 1.5);
    uint32_t nv = mesh_n_vertices(base), nt = mesh_n_triangles(base);
    const uint32_t *bi = mesh_indices(base);
    uint32_t *idx = malloc(sizeof *idx * 3 * nt);
    for (uint32_t i = 0; i < nt; ++i) {
        for (int k = 0; k < 3; ++k) {
            idx[3 * i + (uint32_t)k] = bi[3 * i + (uint32_t)k];
        }
        if (i % 5 == 0) {
            idx[3 * i + 2] = idx[3 * i + 1]; /* two equal corners */
        }
    }
    mesh *deg = NULL;
    CHECK_OK(mesh_create(mesh_positions(base), nv, idx, nt, &deg, NULL), (bo_error *)NULL);
    check_scene("degenerate", deg, 51);
    mesh_destroy(deg);
    free(idx);
    mesh_destroy(base);
    mesh *same = soup_identical(40);
    check_scene("identical", same, 52);
    mesh_destroy(same);
}

/* ---- queries ------------------------------------------------------------------------- */

/* A custom triangle test: the watertight one on the mesh's corners, for q->test. */
typedef struct test_ctx {
    const mesh *m;
    const ray_precise *r;
} test_ctx;

static bool mesh_test(void *ctx, uint32_t prim, float tmin, float tmax, float *t) {
    const test_ctx *c = ctx;
    float a[3], b[3], d[3];
    mesh_triangle(c->m, prim, a, b, d);
    ray_hit h;
    ray_precise r = *c->r;
    r.tmin = tmin;
    r.tmax = tmax;
    if (!ray_triangle_intersect_precise(&r, a, b, d, &h)) {
        return false;
    }
    *t = h.t;
    return true;
}

/* Keyed queries (several key ranges, one empty), a custom test with slack (one ray per
 * packet, its context being the ray), double-precision origins, and a keyed query on a
 * ray_bvh without keys (hits nothing). */
static void test_queries(void) {
    mesh *m = soup_random(1200, 60, 20.0, 2.0);
    aabb b = mesh_bounds(m);
    bvh_tree *t = build(m, BVH_BUILDER_SWEEP, true);
    ray_bvh *rb = flatten(t, m);
    const uint32_t w = 24, h = 24;
    size_t n = (size_t)w * h;
    ray *cam = malloc(sizeof *cam * n);
    ray_precise *rp = malloc(sizeof *rp * n);
    double eye[3] = {-5.0, 12.0, -7.0}, at[3] = {10.0, 10.0, 10.0};
    camera_rays(eye, at, 60.0, w, h, cam);
    uint64_t s = 61;
    for (size_t i = 0; i < n; ++i) {
        rp[i] = to_precise(&cam[i]);
        if (i % 3 != 0) { /* origins between floats */
            for (int k = 0; k < 3; ++k) {
                rp[i].org[k] += (bo_test_rand01(&s) - 0.5) * 1e-5;
            }
        }
    }
    ray_query q;
    ray_query_defaults(&q);
    q.keyed = true;
    q.key_lo = 0;
    q.key_hi = UINT32_MAX;
    ray_hit *hits = malloc(sizeof *hits * n);
    ray_bvh_intersect_packet(rb, rp, (uint32_t)n, &q, hits, NULL);
    int any = 0;
    for (size_t i = 0; i < n; ++i) {
        any += hits[i].prim_idx != RAY_NO_HIT;
    }
    CHECK_EQ(any, 0); /* no keys yet */
    CHECK_GT(check_query("precise origins", rb, rp, n, NULL), (int)n / 4);
    uint32_t *key = malloc(sizeof *key * mesh_n_triangles(m));
    for (uint32_t i = 0; i < mesh_n_triangles(m); ++i) {
        /* Keys that lie together in space for part of the mesh, scattered elsewhere. */
        float p[3][3];
        mesh_triangle(m, i, p[0], p[1], p[2]);
        key[i] = i % 4 == 0 ? i % 7 : (uint32_t)(p[0][0] / 4.0f);
    }
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(ray_bvh_set_keys(rb, key, &err), &err);
    const uint32_t ranges[4][2] = {{0, 2}, {3, 3}, {1, 5}, {5, 2}};
    for (int i = 0; i < 4; ++i) {
        q.key_lo = ranges[i][0];
        q.key_hi = ranges[i][1];
        char what[64];
        snprintf(what, sizeof what, "keys %u..%u", q.key_lo, q.key_hi);
        int hit = check_query(what, rb, rp, n, &q);
        CHECK(i == 3 ? hit == 0 : hit > 0);
    }
    /* A custom test needs each ray as its context: packets of one ray each here, but
     * through the packet kernel, with the slack widening every lane's boxes. */
    ray_query_defaults(&q);
    q.test = mesh_test;
    q.slack = 0.01f;
    int bad = 0, hit = 0;
    for (size_t i = 0; i < n; ++i) {
        test_ctx ctx = {m, &rp[i]};
        q.test_ctx = &ctx;
        ray_hit ref, got;
        (void)ray_bvh_intersect_query(rb, &rp[i], &q, &ref, NULL);
        ray_bvh_intersect_packet(rb, &rp[i], 1, &q, &got, NULL);
        bad += !same_hit(&ref, &got);
        hit += got.prim_idx != RAY_NO_HIT;
    }
    CHECK_EQ(bad, 0);
    CHECK_GT(hit, (int)n / 4);
    /* A bad slack: no hits, as for the single-ray query. */
    q.test = NULL;
    q.slack = NAN;
    CHECK_EQ(check_query("NaN slack", rb, rp, 16, &q), 0);
    free(key);
    free(hits);
    free(rp);
    free(cam);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    (void)b;
    mesh_destroy(m);
}

/* ---- batches, deep trees, arguments -------------------------------------------------- */

static void test_batches(void) {
    mesh *m = soup_random(2000, 70, 20.0, 2.0);
    bvh_tree *t = build(m, BVH_BUILDER_SWEEP, true);
    ray_bvh *rb = flatten(t, m);
    const uint32_t w = 48, h = 40;
    size_t n = (size_t)w * h - 5; /* a last packet of three */
    ray *cam = malloc(sizeof *cam * w * h);
    double eye[3] = {10.0, 10.0, -15.0}, at[3] = {10.0, 10.0, 10.0};
    camera_rays(eye, at, 60.0, w, h, cam);
    ray_hit *ref = malloc(sizeof *ref * n), *got = malloc(sizeof *got * n);
    uint8_t *occ_ref = malloc(n), *occ = malloc(n);
    bo_error err;
    bo_error_clear(&err);
    ray_counters c_ref = {0, 0};
    CHECK_OK(ray_bvh_intersect_batch(rb, cam, n, NULL, ref, NULL, NULL, &err), &err);
    CHECK_OK(ray_bvh_occluded_batch(rb, cam, n, NULL, occ_ref, NULL, &c_ref, &err), &err);
    const ray_batch_config cfgs[4] = {{1, 256}, {2, 1}, {3, 13}, {2, 64}};
    ray_counters c_first = {0, 0};
    for (int i = 0; i < 4; ++i) {
        ray_counters c = {0, 0}, c_occ = {0, 0};
        memset(got, 0xa5, sizeof *got * n);
        memset(occ, 0xa5, n);
        CHECK_OK(ray_bvh_intersect_batch_packets(rb, cam, n, &cfgs[i], got, &c, &err), &err);
        CHECK_OK(ray_bvh_occluded_batch_packets(rb, cam, n, &cfgs[i], occ, &c_occ, &err), &err);
        int bad = 0;
        for (size_t k = 0; k < n; ++k) {
            bad += !same_hit(&got[k], &ref[k]) || occ[k] != occ_ref[k];
        }
        CHECK_EQ(bad, 0);
        /* Packets are rays[8k..8k+8) whatever the chunks: the same work every time. */
        if (i == 0) {
            c_first = c;
            if (g_width != 2) {
                /* Each ray visits at least the nodes and triangles its single-ray
                 * traversal needs (the packet's order culls no more), and not many more
                 * on coherent camera rays. */
                ray_counters c_single = {0, 0};
                CHECK_OK(ray_bvh_intersect_batch(rb, cam, n, NULL, ref, NULL, &c_single, &err),
                         &err);
                CHECK_GE(c.node_visits, c_single.node_visits);
                CHECK_GE(c.tri_tests, c_single.tri_tests);
                CHECK_LT(c.node_visits, 2 * c_single.node_visits);
            }
        }
        CHECK(counters_equal(&c, &c_first));
    }
    /* Arguments, as the single-ray batches. */
    ray_batch_config bad_cfg = {0, 8};
    CHECK_EQ(ray_bvh_intersect_batch_packets(rb, cam, n, &bad_cfg, got, NULL, NULL),
             BO_ERR_INVALID_ARG);
    bo_error_clear(&err);
    ray_batch_config many = {5000, 8};
    CHECK_EQ(ray_bvh_occluded_batch_packets(rb, cam, n, &many, occ, NULL, &err), BO_ERR_LIMIT);
    CHECK_EQ(ray_bvh_intersect_batch_packets(rb, NULL, n, NULL, got, NULL, NULL),
             BO_ERR_INVALID_ARG);
    CHECK_OK(ray_bvh_occluded_batch_packets(rb, NULL, 0, NULL, NULL, NULL, NULL),
             (bo_error *)NULL);
    ray_bvh_intersect_packet(rb, NULL, 0, NULL, NULL, NULL); /* nothing to do */
    free(occ);
    free(occ_ref);
    free(got);
    free(ref);
    free(cam);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(m);
}

static void test_deep_tree(void) {
    mesh *m = soup_random(700, 71, 20.0, 2.0);
    bvh_tree *t = caterpillar(m);
    ray_bvh *rb = flatten(t, m);
    ray_bvh_info info;
    ray_bvh_get_info(rb, &info);
    CHECK_GE(info.depth * (g_width - 1) + 2, 256u); /* beyond the local stack */
    aabb b = mesh_bounds(m);
    ray *rnd = malloc(sizeof *rnd * 200);
    random_rays(&b, 72, 200, rnd);
    CHECK_GT(check_rays("caterpillar", rb, rnd, 200), 0);
    ray *cam = malloc(sizeof *cam * 16 * 16);
    double eye[3] = {-10.0, 5.0, -10.0}, at[3] = {10.0, 10.0, 10.0};
    camera_rays(eye, at, 50.0, 16, 16, cam);
    CHECK_GT(check_rays("caterpillar camera", rb, cam, 256), 0);
    ray_hit *ref = malloc(sizeof *ref * 256), *got = malloc(sizeof *got * 256);
    bo_error err;
    bo_error_clear(&err);
    ray_batch_config cfg = {2, 32};
    CHECK_OK(ray_bvh_intersect_batch(rb, cam, 256, &cfg, ref, NULL, NULL, &err), &err);
    CHECK_OK(ray_bvh_intersect_batch_packets(rb, cam, 256, &cfg, got, NULL, &err), &err);
    int bad = 0;
    for (int i = 0; i < 256; ++i) {
        bad += !same_hit(&ref[i], &got[i]);
    }
    CHECK_EQ(bad, 0);
    free(got);
    free(ref);
    free(cam);
    free(rnd);
    ray_bvh_destroy(rb);
    bvh_destroy(t);
    mesh_destroy(m);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_random_soups),   BO_TEST(test_grids_and_rooms),
        BO_TEST(test_extreme_scales), BO_TEST(test_degenerate_and_ties),
        BO_TEST(test_queries),        BO_TEST(test_batches),
        BO_TEST(test_deep_tree),
    };
    /* Width 8 and 4 with each instruction-set cap (capped again to what the CPU has; the
     * packet kernels are AVX2 from an AVX2 cap up, SSE2 below), then width 2 (single
     * rays behind the packet API). */
    static const struct {
        uint32_t width;
        ray_isa isa;
        const char *name;
    } runs[] = {
        {8, RAY_ISA_AVX512, "8, AVX-512"}, {8, RAY_ISA_AVX2, "8, AVX2"},
        {8, RAY_ISA_SSE2, "8, SSE2"},     {4, RAY_ISA_AVX2, "4, AVX2"},
        {4, RAY_ISA_SSE2, "4, SSE2"},     {2, RAY_ISA_AUTO, "2"},
    };
    int rc = 0;
    for (size_t i = 0; i < sizeof runs / sizeof runs[0]; ++i) {
        g_width = runs[i].width;
        g_isa = runs[i].isa;
        fprintf(stderr, "-- node width %s\n", runs[i].name);
        rc |= bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    }
    return rc;
}
