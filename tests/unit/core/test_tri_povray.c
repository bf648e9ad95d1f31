/* POV-Ray's triangle numerics (core/src/tri_povray.c) against hand-computed values: the
 * hit, the edge and window boundaries, the dominant-axis ties, the P1/P2 swap, float
 * storage, the two cross-product orders, mesh{} merging, the object-space ray, the
 * smooth normal. Values written as hex literals were computed with the formulas of
 * docs/povray-rules.md section 3 in Python (IEEE double, no FMA), independently of the
 * C code. */
#include "check.h"
#include "core/scene.h"
#include "tri_povray.h"

#include <float.h>

#define TOL 1e-12

/* A scene_mesh over caller-owned arrays: n_tris faces of unshared corners, in order. */
typedef struct fixture {
    scene_mesh m;
    uint32_t idx[12], nidx[12];
    uint8_t flags[4];
} fixture;

static void fixture_init(fixture *f, scene_mesh_kind kind, float *pos, uint32_t n_tris) {
    memset(f, 0, sizeof *f);
    f->m.kind = kind;
    f->m.n_triangles = n_tris;
    f->m.n_vertices = 3 * n_tris;
    f->m.positions = pos;
    f->m.indices = f->idx;
    f->m.tri_flags = f->flags;
    for (uint32_t i = 0; i < 3 * n_tris; ++i) {
        f->idx[i] = i;
        f->nidx[i] = i;
    }
}

/* Sets up n_tris faces of a mesh or mesh2 over the float corners v. */
static void setup_f32(scene_mesh_kind kind, const float *v, uint32_t n_tris, pov_tri *out) {
    float pos[36];
    memcpy(pos, v, sizeof(float) * 9 * n_tris);
    fixture f;
    fixture_init(&f, kind, pos, n_tris);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(core__pov_tri_setup_mesh(&f.m, out, &err), &err);
}

/* A plain triangle (normals NULL) or smooth_triangle over double world corners. */
static pov_tri setup_plain(const double v[9], const double *normals, uint8_t flags) {
    float pos[9];
    double p64[9], n64[9];
    for (int k = 0; k < 9; ++k) {
        pos[k] = (float)v[k];
        p64[k] = v[k];
        n64[k] = normals ? normals[k] : 0.0;
    }
    fixture f;
    fixture_init(&f, normals ? SCENE_MESH_SMOOTH_TRIANGLE : SCENE_MESH_TRIANGLE, pos, 1);
    f.m.positions_f64 = p64;
    f.m.normals_f64 = normals ? n64 : NULL;
    f.flags[0] = flags;
    pov_tri t;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(core__pov_tri_setup_mesh(&f.m, &t, &err), &err);
    return t;
}

static bool hit(const pov_tri *t, double ox, double oy, double oz, double dx, double dy, double dz,
                double *depth) {
    double o[3] = {ox, oy, oz}, d[3] = {dx, dy, dz};
    return core__pov_tri_intersect(t, o, d, depth);
}

/* A ray straight down onto the z = 0 plane from height 5. */
static bool hit_down(const pov_tri *t, double x, double y) {
    double depth = -1.0;
    bool h = hit(t, x, y, 5.0, 0, 0, -1, &depth);
    if (h) {
        CHECK_DBL_EQ(depth, 5.0);
    }
    return h;
}

/* T: (0,0,0), (4,0,0), (0,4,0), in the plane z = 0 with normal (0,0,-1) for both cross
 * product orders; no swap. R: the same corners with the last two exchanged. */
static const float tri_t[9] = {0, 0, 0, 4, 0, 0, 0, 4, 0};
static const double tri_t64[9] = {0, 0, 0, 4, 0, 0, 0, 4, 0};
static const float tri_r[9] = {0, 0, 0, 0, 4, 0, 4, 0, 0};
static const double tri_r64[9] = {0, 0, 0, 0, 4, 0, 4, 0, 0};

/* The three records of T: mesh2, mesh and plain. */
static void setup_t_all(pov_tri t[3]) {
    setup_f32(SCENE_MESH_MESH2, tri_t, 1, &t[0]);
    setup_f32(SCENE_MESH_MESH, tri_t, 1, &t[1]);
    t[2] = setup_plain(tri_t64, NULL, 0);
}

/* N = (0,0,-16)/16, d = -0: t = 5 exactly from z = 5; both sides hit. */
static void test_hit_middle(void) {
    pov_tri t[3];
    setup_t_all(t);
    CHECK_EQ(t[0].precision, POV_TRI_F32);
    CHECK_EQ(t[2].precision, POV_TRI_F64);
    CHECK_DBL_EQ(t[0].f32.n[2], -1.0);
    CHECK_DBL_EQ(t[2].f64.n[2], -1.0);
    for (int i = 0; i < 3; ++i) {
        CHECK_EQ(t[i].axis, POV_TRI_Z);
        CHECK(hit_down(&t[i], 1.0, 1.0));
        double depth = -1.0;
        CHECK(hit(&t[i], 1, 1, -5, 0, 0, 1, &depth));
        CHECK_DBL_EQ(depth, 5.0);
        depth = -1.0; /* a miss leaves depth alone */
        CHECK(!hit(&t[i], 9, 9, 5, 0, 0, -1, &depth));
        CHECK_DBL_EQ(depth, -1.0);
    }
}

/* Each point is outside exactly one edge of T and inside the other two, so each edge
 * test alone must reject it. */
static void test_miss_outside_each_edge(void) {
    pov_tri t[3];
    setup_t_all(t);
    for (int i = 0; i < 3; ++i) {
        CHECK(!hit_down(&t[i], 1.0, -0.5)); /* below y = 0 */
        CHECK(!hit_down(&t[i], -0.5, 1.0)); /* left of x = 0 */
        CHECK(!hit_down(&t[i], 2.5, 2.5));  /* beyond x + y = 4 */
        CHECK(hit_down(&t[i], 1.0, 0.5));
        CHECK(hit_down(&t[i], 0.5, 1.0));
        CHECK(hit_down(&t[i], 1.5, 2.4));
    }
}

/* A point on an edge or a vertex gives equal products, and POV-Ray's tests reject only
 * on `<`: it is inside. T and U = (4,0,0), (4,4,0), (0,4,0) share the edge x + y = 4
 * and the vertices (4,0,0), (0,4,0): a ray through them hits both; 1e-12 off the edge
 * hits only one. */
static void test_vertex_and_shared_edge(void) {
    static const float tri_u[9] = {4, 0, 0, 4, 4, 0, 0, 4, 0};
    static const double tri_u64[9] = {4, 0, 0, 4, 4, 0, 0, 4, 0};
    pov_tri t[3], u[3];
    setup_t_all(t);
    setup_f32(SCENE_MESH_MESH2, tri_u, 1, &u[0]);
    setup_f32(SCENE_MESH_MESH, tri_u, 1, &u[1]);
    u[2] = setup_plain(tri_u64, NULL, 0);
    for (int i = 0; i < 3; ++i) {
        CHECK(hit_down(&t[i], 0.0, 0.0));
        CHECK(hit_down(&t[i], 2.0, 0.0));
        CHECK(hit_down(&t[i], 0.0, 2.0));
        CHECK(hit_down(&t[i], 2.0, 2.0) && hit_down(&u[i], 2.0, 2.0));
        CHECK(hit_down(&t[i], 4.0, 0.0) && hit_down(&u[i], 4.0, 0.0));
        CHECK(hit_down(&t[i], 0.0, 4.0) && hit_down(&u[i], 0.0, 4.0));
        double above = 2.0 + 1e-12, below = 2.0 - 1e-12;
        CHECK(!hit_down(&t[i], 2.0, above) && hit_down(&u[i], 2.0, above));
        CHECK(hit_down(&t[i], 2.0, below) && !hit_down(&u[i], 2.0, below));
    }
}

/* N = (0,0,-1), origin (0.5, 1, k), direction (1, 0, -k): N.D = k and t = k/k = 1,
 * landing at (1.5, 1) inside T. |N.D| = 1e-10 is not parallel; one ulp less is, and
 * then the ray misses although its t is in range. */
static void test_parallel(void) {
    pov_tri t[3];
    setup_t_all(t);
    double k_in = 1e-10, k_out = nextafter(1e-10, 0.0);
    for (int i = 0; i < 3; ++i) {
        double depth = -1.0;
        CHECK(hit(&t[i], 0.5, 1, k_in, 1, 0, -k_in, &depth));
        CHECK_DBL_EQ(depth, 1.0);
        CHECK(!hit(&t[i], 0.5, 1, k_out, 1, 0, -k_out, &depth));
        CHECK(!hit(&t[i], 0.5, 1, k_out, -1, 0, k_out, &depth));
        CHECK(!hit(&t[i], 0.5, 1, 0.0, 1, 0, 0, &depth));
    }
}

/* From height h straight down, t = -(-0 + -h)/1 = h exactly: the window is
 * 1e-6 <= t <= 1e7, both ends included. */
static void test_depth_window(void) {
    pov_tri t[3];
    setup_t_all(t);
    const double lo = POV_TRI_DEPTH_TOLERANCE, hi = POV_TRI_MAX_DISTANCE;
    for (int i = 0; i < 3; ++i) {
        double depth = -1.0;
        CHECK(hit(&t[i], 1, 1, lo, 0, 0, -1, &depth));
        CHECK_DBL_EQ(depth, lo);
        CHECK(!hit(&t[i], 1, 1, nextafter(lo, 0.0), 0, 0, -1, &depth));
        CHECK(hit(&t[i], 1, 1, hi, 0, 0, -1, &depth));
        CHECK_DBL_EQ(depth, hi);
        CHECK(!hit(&t[i], 1, 1, nextafter(hi, (double)INFINITY), 0, 0, -1, &depth));
        CHECK(!hit(&t[i], 1, 1, 5, 0, 0, 1, &depth)); /* behind the origin */
    }
}

/* max3_coordinate: |Nx| = |Ny| > |Nz| goes to Y; any tie with |Nz| on top goes to Z.
 * A ray along -N through the centroid must hit at the expected depth 2, which a wrong
 * projection (one that drops an axis the plane contains) would not give. */
static void check_axis(const double v[9], uint8_t axis) {
    pov_tri t = setup_plain(v, NULL, 0);
    CHECK_EQ(t.axis, axis);
    float vf[9];
    for (int k = 0; k < 9; ++k) {
        vf[k] = (float)v[k];
    }
    pov_tri tm;
    setup_f32(SCENE_MESH_MESH2, vf, 1, &tm);
    CHECK_EQ(tm.axis, axis);
    double c[3], o[3], d[3], depth = 0.0;
    for (int k = 0; k < 3; ++k) {
        c[k] = (v[k] + v[3 + k] + v[6 + k]) / 3.0;
        o[k] = c[k] + 2.0 * t.f64.n[k];
        d[k] = -t.f64.n[k];
    }
    CHECK(core__pov_tri_intersect(&t, o, d, &depth));
    CHECK_NEAR(depth, 2.0, TOL);
    CHECK(core__pov_tri_intersect(&tm, o, d, &depth));
    CHECK_NEAR(depth, 2.0, 1e-6);
}

static void test_dominant_axis_ties(void) {
    static const double xy_tie[9] = {0, 0, 0, 1, -1, 0, 0, 0, 1}; /* N ~ (1,1,0) */
    static const double xyz_tie[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}; /* N ~ (-1,-1,-1) */
    static const double xz_tie[9] = {0, 0, 0, 0, 1, 0, 1, 0, -1}; /* N ~ (1,0,1) */
    static const double yz_tie[9] = {0, 0, 0, 1, 0, 0, 0, 1, -1}; /* N ~ (0,-1,-1) */
    static const double x_only[9] = {0, 0, 0, 0, 1, 0, 0, 0, 1};  /* N ~ (1,0,0) */
    check_axis(xy_tie, POV_TRI_Y);
    check_axis(xyz_tie, POV_TRI_Z);
    check_axis(xz_tie, POV_TRI_Z);
    check_axis(yz_tie, POV_TRI_Z);
    check_axis(x_only, POV_TRI_X);
}

/* Z dominant, swap iff (P2x-P3x)(P2y-P1y) < (P2y-P3y)(P2x-P1x): for T 0 < -16 is false;
 * for R -16 < 0 is true, so R stores P1 = (0,4,0), P2 = (0,0,0), corner {1,0,2}. The
 * edge tests assume that orientation: R still hits inside and misses outside. */
static void test_swap(void) {
    pov_tri t[3], r[3];
    setup_t_all(t);
    setup_f32(SCENE_MESH_MESH2, tri_r, 1, &r[0]);
    setup_f32(SCENE_MESH_MESH, tri_r, 1, &r[1]);
    r[2] = setup_plain(tri_r64, NULL, 0);
    for (int i = 0; i < 3; ++i) {
        CHECK_EQ(t[i].corner[0], 0);
        CHECK_EQ(t[i].corner[1], 1);
        CHECK_EQ(r[i].corner[0], 1);
        CHECK_EQ(r[i].corner[1], 0);
        CHECK_EQ(r[i].corner[2], 2);
        CHECK(hit_down(&r[i], 1.0, 1.0));
        CHECK(hit_down(&r[i], 2.0, 2.0));
        CHECK(!hit_down(&r[i], 2.5, 2.5));
        CHECK(!hit_down(&r[i], 1.0, -0.5));
    }
    CHECK_DBL_EQ(r[0].f32.p[0][1], 4.0);
    CHECK_DBL_EQ(r[0].f32.p[1][1], 0.0);
    CHECK_DBL_EQ(r[2].f64.p[0][1], 4.0);
    CHECK_DBL_EQ(r[2].f64.p[1][1], 0.0);
}

/* (60000,0,0), (60000,0,1), (60001,1,0): N = (1,-1,0)/sqrt(2), -N.P1 = -42426.40687...
 * A mesh2 stores d as the float -42426.40625, and its hit depth follows that float:
 * a ray along -x from (60010, 0.25, 0.5) meets the plane at 9.749851643090702, not at
 * the 9.75 of the double plane, which the plain triangle reproduces to 5e-12 (and not at
 * 9.748973 either, what float N with a double d would give). */
static void test_far_float_distance(void) {
    static const float v[9] = {60000, 0, 0, 60000, 0, 1, 60001, 1, 0};
    static const double v64[9] = {60000, 0, 0, 60000, 0, 1, 60001, 1, 0};
    pov_tri tm, tp = setup_plain(v64, NULL, 0);
    setup_f32(SCENE_MESH_MESH2, v, 1, &tm);
    const double d_double = -0x1.4b74d0516bc5fp+15;
    CHECK_DBL_EQ(tm.f32.d, -42426.40625);
    CHECK_DBL_EQ(tm.f32.n[0], 0x1.6a09e6p-1);
    CHECK((double)tm.f32.d != d_double);
    CHECK_DBL_EQ(tp.f64.d, d_double);
    CHECK_EQ(tm.axis, POV_TRI_Y);
    double dm = 0.0, dp = 0.0;
    CHECK(hit(&tm, 60010, 0.25, 0.5, -1, 0, 0, &dm));
    CHECK(hit(&tp, 60010, 0.25, 0.5, -1, 0, 0, &dp));
    CHECK_DBL_EQ(dm, 0x1.37fec8df7da55p+3);
    CHECK_DBL_EQ(dp, 0x1.37ffffffff411p+3);
    CHECK_DBL_GT(fabs(dm - dp), 1e-4);
}

/* Float corners (found by a search) for which (P1-P2)x(P3-P2) and (P3-P1)x(P2-P1) round
 * differently: the plain triangle's double Nx ends in ...1ca, the mesh order's in ...1cb,
 * and the near-zero d rounds to float differently from each: the mesh2 stores
 * 0x1.05ef36p-22, the plain order would give 0x1.05ef38p-22. */
static void test_cross_product_order(void) {
    static const float v[9] = {0x1.72338cp+3f, -0x1.55546ep+2f, -0x1.33f69ap-2f,
                               0x1.5572cap+3f, 0x1.c84ff6p+0f,  -0x1.2faf30p+2f,
                               0x1.8b3104p+4f, -0x1.3d614ep+3f, -0x1.9efe72p+0f};
    double v64[9];
    for (int k = 0; k < 9; ++k) {
        v64[k] = (double)v[k];
    }
    pov_tri tm, tp = setup_plain(v64, NULL, 0);
    setup_f32(SCENE_MESH_MESH2, v, 1, &tm);
    CHECK_DBL_EQ(tp.f64.n[0], 0x1.11aced4da41cap-2);
    CHECK_DBL_EQ(tp.f64.n[1], 0x1.11acee64713efp-1);
    CHECK_DBL_EQ(tp.f64.n[2], 0x1.9a8365a373c20p-1);
    CHECK_DBL_EQ(tp.f64.d, 0x1.05ef370980000p-22);
    CHECK_DBL_EQ(tm.f32.d, 0x1.05ef36p-22);
    CHECK_DBL_EQ(tm.f32.n[0], 0x1.11aceep-2);
    /* Both swap (Z dominant). The mesh's Perp is normalized and scaled in float steps:
     * its x is -0x1.b4df92p-6, where the double steps, rounded once, give -0x1.b4df90p-6
     * (the plain smooth_triangle keeps the double -0x1.b4df90bc82591p-6). */
    CHECK_EQ(tm.corner[0], 1);
    CHECK_EQ(tp.corner[0], 1);
    CHECK_DBL_EQ(tm.f32.perp[0], -0x1.b4df92p-6);
    CHECK_DBL_EQ(tm.f32.perp[1], -0x1.901672p-4);
    CHECK_DBL_EQ(tm.f32.perp[2], 0x1.2f2198p-4);
    static const double up[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    pov_tri ts = setup_plain(v64, up, 0);
    CHECK_DBL_EQ(ts.f64.perp[0], -0x1.b4df90bc82591p-6);
    CHECK_DBL_EQ(ts.f64.perp[2], 0x1.2f219781b9cd4p-4);
}

/* Normalization multiplies by 1/L (3.7.0): N = (3,-0,4) * (1/5) has Nx =
 * 0.6000000000000001, where (3,-0,4)/5 would give 0.6. */
static void test_normalize_by_reciprocal(void) {
    static const double v[9] = {4, 0, -3, 0, 0, 0, 0, 1, 0};
    pov_tri t = setup_plain(v, NULL, 0);
    CHECK_DBL_EQ(t.f64.n[0], 0x1.3333333333334p-1);
    CHECK_DBL_EQ(t.f64.n[2], 0.8);
    double o[3] = {0, 0, 0}, d[3] = {3, 0, 4}, oo[3], od[3], len = 0.0;
    mat4 id = mat4_identity();
    core__pov_ray_to_object(&id, o, d, oo, od, &len);
    CHECK_DBL_EQ(len, 5.0);
    CHECK_DBL_EQ(od[0], 0x1.3333333333334p-1);
}

/* MInvTransPoint sums left to right: x' = ((1*1 + 1*1e16) + 1*(-1e16)) + 0 = 0, where
 * 1 + (1e16 - 1e16) would give 1. No transform copies the ray with len 1. */
static void test_ray_to_object_order(void) {
    mat4 inv = mat4_identity();
    inv.m[1][0] = 1e16;
    inv.m[2][0] = -1e16;
    double o[3] = {1, 1, 1}, d[3] = {0, 0, 1}, oo[3], od[3], len = 0.0;
    core__pov_ray_to_object(&inv, o, d, oo, od, &len);
    CHECK_DBL_EQ(oo[0], 0.0);
    CHECK_DBL_EQ(oo[1], 1.0);
    CHECK_DBL_EQ(len, 1e16);
    CHECK_DBL_EQ(od[0], -1.0);
    core__pov_ray_to_object(NULL, o, d, oo, od, &len);
    CHECK_DBL_EQ(len, 1.0);
    CHECK_DBL_EQ(oo[0], 1.0);
    CHECK_DBL_EQ(od[2], 1.0);
}

/* A mesh2 (0,0,0), (1,0,0), (0,1,0) scaled by 1e5 (inverse diag(1/1e5), as POV-Ray
 * builds it). A world ray 0.05 above the surface has object t = 5e-7 < 1e-6: no hit,
 * as in POV-Ray. 0.2 above gives t = 2e-6 and world depth t/len = 0.2. The same
 * triangle as a plain (world-space) triangle is hit at 0.05. */
static void test_object_space_scale(void) {
    static const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    static const double w64[9] = {0, 0, 0, 1e5, 0, 0, 0, 1e5, 0};
    pov_tri tm, tp = setup_plain(w64, NULL, 0);
    setup_f32(SCENE_MESH_MESH2, v, 1, &tm);
    mat4 inv = mat4_identity();
    for (int k = 0; k < 3; ++k) {
        inv.m[k][k] = 1.0 / 1e5;
    }
    double d[3] = {0, 0, -1}, oo[3], od[3], len = 0.0, depth = -1.0;
    double near[3] = {25000, 25000, 0.05}, far[3] = {25000, 25000, 0.2};
    core__pov_ray_to_object(&inv, near, d, oo, od, &len);
    CHECK_DBL_EQ(len, 1e-5);
    CHECK_NEAR(oo[2], 5e-7, TOL);
    CHECK(!core__pov_tri_intersect(&tm, oo, od, &depth));
    core__pov_ray_to_object(&inv, far, d, oo, od, &len);
    CHECK(core__pov_tri_intersect(&tm, oo, od, &depth));
    CHECK_NEAR(depth, 2e-6, TOL);
    CHECK_NEAR(depth / len, 0.2, 1e-9);
    CHECK(core__pov_tri_intersect(&tp, near, d, &depth));
    CHECK_NEAR(depth, 0.05, TOL);
}

/* mesh{} replays POV-Ray's hashes; mesh2 does not. A = (0,0,0), (1,0,0), (0,1,0) with
 * N = (0,0,-1); B = (0,0,0), (1,0,e), (0,1,0), e = 1e-11f, with N ~ (e,0,-1). B's
 * corner (1,0,e) is within 1e-10 of A's (1,0,0) and in the same bucket, and so is its
 * normal of A's: in a mesh{} B is stored with A's corner and A's normal. */
static void test_mesh_hash_merging(void) {
    const float e = 1e-11f;
    const float v[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, e, 0, 1, 0};
    pov_tri tm[2], t2[2];
    setup_f32(SCENE_MESH_MESH, v, 2, tm);
    setup_f32(SCENE_MESH_MESH2, v, 2, t2);
    CHECK_DBL_EQ(tm[1].f32.p[1][2], 0.0);
    CHECK_DBL_EQ(tm[1].f32.n[0], 0.0);
    CHECK_DBL_EQ(tm[1].f32.n[2], -1.0);
    CHECK_DBL_EQ(t2[1].f32.p[1][2], e);
    CHECK_DBL_EQ(t2[1].f32.n[0], e);
    CHECK(hit_down(&tm[1], 0.25, 0.25));
}

/* POV-Ray merges only within a bucket, (int)(326x) ^ (int)(694.7y) ^ (int)(1423.6z) mod
 * 1000, and takes the newest match. For corners (0,1,z) near z = 1/1423.6, with floats
 * z1 < z2 < z3 < z4 one ulp (5.8e-11) apart: 1423.6 z1 < 1 <= 1423.6 z2. In parse order
 * z2, z1, z4, z3: z1 stays (other bucket), z4 stays (1.2e-10 from z2), z3 matches both
 * z2 and z4 and gets the newer, z4. */
static void test_mesh_hash_buckets(void) {
    const float z[4] = {0x1.704880p-11f, 0x1.704882p-11f, 0x1.704884p-11f, 0x1.704886p-11f};
    const int order[4] = {1, 0, 3, 2};
    float v[36];
    for (int i = 0; i < 4; ++i) {
        const float tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, z[order[i]]};
        memcpy(v + 9 * i, tri, sizeof tri);
    }
    pov_tri t[4];
    setup_f32(SCENE_MESH_MESH, v, 4, t);
    CHECK_DBL_EQ(t[0].f32.p[2][2], z[1]);
    CHECK_DBL_EQ(t[1].f32.p[2][2], z[0]);
    CHECK_DBL_EQ(t[2].f32.p[2][2], z[3]);
    CHECK_DBL_EQ(t[3].f32.p[2][2], z[3]);
}

/* The vertex normals of a smooth mesh{} triangle enter the normal hash before any later
 * face normal: a flat face whose normal is (0,0,-1) is stored with the earlier vertex
 * normal (5e-11,0,-1), which matches it within 1e-10. */
static void test_mesh_hash_vertex_normals(void) {
    float pos[18];
    memcpy(pos, tri_t, sizeof tri_t);
    memcpy(pos + 9, tri_t, sizeof tri_t);
    float nrm[18] = {5e-11f, 0, -1, 0.6f, 0, -0.8f, 0, 0, -1};
    fixture f;
    fixture_init(&f, SCENE_MESH_MESH, pos, 2);
    f.m.n_normals = 6;
    f.m.normals = nrm;
    f.m.normal_indices = f.nidx;
    f.flags[1] = SCENE_TRI_FLAT;
    nrm[9] = 1.0f; /* the flat face's placeholders, which POV-Ray never hashes */
    nrm[13] = nrm[17] = 0.0f;
    nrm[12] = nrm[15] = 1.0f;
    pov_tri t[2];
    CHECK_OK(core__pov_tri_setup_mesh(&f.m, t, NULL), NULL);
    for (int i = 0; i < 2; ++i) {
        CHECK_DBL_EQ(t[i].f32.n[0], 5e-11f);
        CHECK_DBL_EQ(t[i].f32.n[2], -1.0);
    }
}

/* A zero-area mesh2 face keeps a zero normal, d = 0 and axis X, and is never hit; a
 * plain triangle gets DEGENERATE_FLAG; so does a smooth_triangle whose normals straddle
 * its plane, or one the scene flagged. */
static void test_degenerate(void) {
    static const float line[9] = {0, 0, 0, 1, 1, 1, 2, 2, 2};
    static const double line64[9] = {0, 0, 0, 1, 1, 1, 2, 2, 2};
    pov_tri tm;
    setup_f32(SCENE_MESH_MESH2, line, 1, &tm);
    for (int k = 0; k < 3; ++k) {
        CHECK_DBL_EQ(tm.f32.n[k], 0.0);
    }
    CHECK_DBL_EQ(tm.f32.d, 0.0);
    CHECK_EQ(tm.axis, POV_TRI_X);
    CHECK_EQ(tm.flags, 0);
    double depth;
    CHECK(!hit(&tm, 1, 1, 2, 0, 0, -1, &depth));
    pov_tri tp = setup_plain(line64, NULL, 0);
    CHECK_EQ(tp.flags, POV_TRI_DEGENERATE);
    static const double up[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    static const double straddle[9] = {0, 0, 1, 0, 0, 1, 0, 0, -1};
    static const double edge_on[9] = {0, 0, 1, 0, 0, 1, 1, 0, 0};
    CHECK_EQ(setup_plain(tri_t64, up, 0).flags, 0);
    CHECK_EQ(setup_plain(tri_t64, straddle, 0).flags, POV_TRI_DEGENERATE);
    CHECK_EQ(setup_plain(tri_t64, edge_on, 0).flags, POV_TRI_DEGENERATE);
    CHECK_EQ(setup_plain(tri_t64, NULL, SCENE_TRI_DEGENERATE).flags, POV_TRI_DEGENERATE);
    pov_tri s = setup_plain(tri_t64, straddle, 0);
    CHECK(!hit_down(&s, 1.0, 1.0));
}

/* T with v_axis Y (|P3-P2| = (4,4,0): the tie goes to Y) and Perp = (1/4, 1/4, 0), so
 * u = (x + y)/4 and v = y / (4u): N1 at P1 (u = 0 < 1e-10), N2 at P2, N3 at P3, the mean
 * of N2 and N3 halfway between. For the swapped R, P1 is scene corner 1. */
static void test_smooth_normal(void) {
    static const double nv[9] = {0, 0, 1, 1, 0, 0, 0, 1, 0};
    pov_tri t = setup_plain(tri_t64, nv, 0);
    pov_tri tm;
    setup_f32(SCENE_MESH_MESH2, tri_t, 1, &tm);
    CHECK_EQ(t.v_axis, POV_TRI_Y);
    CHECK_NEAR(t.f64.perp[0], 0.25, TOL);
    CHECK_NEAR(t.f64.perp[1], 0.25, TOL);
    CHECK_NEAR(tm.f32.perp[0], 0.25, 1e-7);
    static const double at[4][3] = {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}, {2, 2, 0}};
    static const double want[4][3] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0.5, 0.5, 0}};
    for (int i = 0; i < 4; ++i) {
        double got[3], gotm[3];
        core__pov_tri_smooth_normal(&t, &nv[0], &nv[3], &nv[6], at[i], got);
        core__pov_tri_smooth_normal(&tm, &nv[0], &nv[3], &nv[6], at[i], gotm);
        for (int k = 0; k < 3; ++k) {
            CHECK_NEAR(got[k], want[i][k], TOL);
            CHECK_NEAR(gotm[k], want[i][k], 1e-6);
        }
    }
    double got[3];
    core__pov_tri_smooth_normal(&t, &nv[0], &nv[3], &nv[6], at[0], got);
    CHECK_DBL_EQ(got[2], 1.0); /* exactly N1 */
    pov_tri r = setup_plain(tri_r64, nv, 0);
    static const double r_p1[3] = {0, 4, 0};
    core__pov_tri_smooth_normal(&r, &nv[3 * r.corner[0]], &nv[3 * r.corner[1]],
                                &nv[3 * r.corner[2]], r_p1, got);
    CHECK_DBL_EQ(got[0], 1.0); /* the normal given with scene corner 1 */
}

/* mesh{} with more distinct corners than the vertex table's first size (256): each
 * face's stored corners are its own, whatever the table's growth moved meanwhile. */
static void test_mesh_hash_growth(void) {
    enum { N = 200 };
    float *pos = malloc(sizeof(float) * 9 * N);
    uint32_t *idx = malloc(sizeof(uint32_t) * 3 * N);
    uint8_t *flags = calloc(N, 1);
    pov_tri *out = malloc(sizeof *out * N);
    CHECK(pos && idx && flags && out);
    for (uint32_t i = 0; pos && idx && i < 3 * N; ++i) {
        idx[i] = i;
        pos[3 * i] = (float)i;
        pos[3 * i + 1] = (float)(i % 3 == 1);
        pos[3 * i + 2] = (float)(i % 3 == 2) + 0.5f * (float)i;
    }
    scene_mesh m;
    memset(&m, 0, sizeof m);
    m.kind = SCENE_MESH_MESH;
    m.n_triangles = N;
    m.n_vertices = 3 * N;
    m.positions = pos;
    m.indices = idx;
    m.tri_flags = flags;
    bo_error err;
    bo_error_clear(&err);
    if (pos && idx && flags && out) {
        CHECK_OK(core__pov_tri_setup_mesh(&m, out, &err), &err);
        for (uint32_t t = 0; t < N; ++t) {
            for (int c = 0; c < 3; ++c) {
                const float *want = pos + 3 * (3 * (size_t)t + out[t].corner[c]);
                CHECK_EQ(memcmp(out[t].f32.p[c], want, 3 * sizeof(float)), 0);
            }
        }
    }
    free(out);
    free(flags);
    free(idx);
    free(pos);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_hit_middle),
        BO_TEST(test_miss_outside_each_edge),
        BO_TEST(test_vertex_and_shared_edge),
        BO_TEST(test_parallel),
        BO_TEST(test_depth_window),
        BO_TEST(test_dominant_axis_ties),
        BO_TEST(test_swap),
        BO_TEST(test_far_float_distance),
        BO_TEST(test_cross_product_order),
        BO_TEST(test_normalize_by_reciprocal),
        BO_TEST(test_ray_to_object_order),
        BO_TEST(test_object_space_scale),
        BO_TEST(test_mesh_hash_merging),
        BO_TEST(test_mesh_hash_buckets),
        BO_TEST(test_mesh_hash_vertex_normals),
        BO_TEST(test_mesh_hash_growth),
        BO_TEST(test_degenerate),
        BO_TEST(test_smooth_normal),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
