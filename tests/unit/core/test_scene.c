/* The scene model in core: camera resolution against hand-computed values (POV-Ray's
 * fixed order), transforms (rotate order, matrix layout, inverse), materials, flatten. */
#include "check.h"
#include "core/camera.h"
#include "core/mat4.h"
#include "core/scene.h"

#define TOL 1e-12

static void check_vec(const double *got, double x, double y, double z) {
    CHECK_NEAR(got[0], x, TOL);
    CHECK_NEAR(got[1], y, TOL);
    CHECK_NEAR(got[2], z, TOL);
}

static void set3(double *v, double x, double y, double z) {
    v[0] = x;
    v[1] = y;
    v[2] = z;
}

static void test_camera_defaults(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    check_vec(v.location, 0, 0, 0);
    check_vec(v.direction, 0, 0, 1);
    check_vec(v.up, 0, 1, 0);
    check_vec(v.right, 1.33, 0, 0); /* 1.33, not 4/3 */
    CHECK(!v.sky_parallel);
}

/* angle only: direction = normalize(direction) * |right| / (2 tan(A/2)). */
static void test_camera_angle(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    c.has_angle = true;
    c.angle = 90;
    set3(c.direction, 0, 0, 7); /* length does not matter */
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    check_vec(v.direction, 0, 0, 1.33 / 2.0);
    check_vec(v.right, 1.33, 0, 0);
}

/* Scene A of the test scenes: location <3,4,-6> look_at <0,0.5,0> right x*4/3 angle 50.
 * Expected values computed by hand (python, the formulas of reference section 3). */
static void test_camera_look_at_angle(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    set3(c.location, 3, 4, -6);
    set3(c.look_at, 0, 0.5, 0);
    c.has_look_at = true;
    set3(c.right, 4.0 / 3.0, 0, 0);
    c.has_angle = true;
    c.angle = 50;
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    check_vec(v.location, 3, 4, -6);
    check_vec(v.direction, -0.5668520247509523, -0.6613273622094444, 1.1337040495019046);
    check_vec(v.right, 1.1925695879998877, 0.0, 0.5962847939999438);
    check_vec(v.up, -0.2068689435979396, 0.8865811868483126, 0.4137378871958792);
}

/* The order is fixed: the same fields give the same view whatever was "written" first;
 * here, sky tilt as in scene B. */
static void test_camera_sky_tilt(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    set3(c.location, 0.5, 2, -5);
    set3(c.look_at, 0, 0.8, 0);
    c.has_look_at = true;
    set3(c.right, 4.0 / 3.0, 0, 0);
    set3(c.sky, 0.15, 1, 0);
    c.has_angle = true;
    c.angle = 55;
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    check_vec(v.direction, -0.12394464917471334, -0.29746715801931206, 1.2394464917471337);
    check_vec(v.right, 1.3159486798417686, -0.19739230197626528, 0.0842207155098732);
    check_vec(v.up, 0.12860860766804438, 0.9613168653975033, 0.2435769084622052);
}

/* right -x*4/3 with look_at mirrors: the handedness test flips the right vector. */
static void test_camera_mirrored(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    set3(c.location, 3, 4, -6);
    set3(c.look_at, 0, 0.5, 0);
    c.has_look_at = true;
    set3(c.right, -4.0 / 3.0, 0, 0);
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    check_vec(v.direction, -0.39649116027305387, -0.46257302031856284, 0.7929823205461077);
    check_vec(v.right, -1.1925695879998877, 0.0, -0.5962847939999438);
    check_vec(v.up, -0.2068689435979396, 0.8865811868483126, 0.4137378871958792);
}

/* Without look_at, sky is ignored and non-orthogonal vectors are kept as given. */
static void test_camera_no_look_at_keeps_vectors(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    set3(c.up, 0.2, 1, 0.1);
    set3(c.direction, 0.1, 0, 2);
    set3(c.sky, 1, 0, 0);
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    check_vec(v.up, 0.2, 1, 0.1);
    check_vec(v.direction, 0.1, 0, 2);
    check_vec(v.right, 1.33, 0, 0);
}

/* Looking straight along sky: the cross product vanishes and the old right is kept. */
static void test_camera_sky_parallel(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    set3(c.look_at, 0, 5, 0);
    c.has_look_at = true;
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    CHECK(v.sky_parallel);
    check_vec(v.direction, 0, 1, 0); /* |direction| = 1 kept */
    check_vec(v.right, 1.33, 0, 0);
    /* u = d x r = (0,1,0) x (1,0,0) = (0,0,-1) */
    check_vec(v.up, 0, 0, -1);
}

/* Transforms come last: location as a point, the rest as directions. */
static void test_camera_transform_last(void) {
    scene_camera c;
    scene_camera_defaults(&c);
    double deg[3] = {0, 90, 0}, t[3] = {1, 2, 3};
    mat4 r = mat4_rotate(deg), tr = mat4_translate(t);
    c.transform = mat4_mul(&r, &tr);
    set3(c.location, 0, 0, -5);
    scene_camera_view v;
    CHECK_OK(scene_camera_resolve(&c, &v, NULL), NULL);
    /* rotate y 90: x' = x cos b + z sin b = z, z' = -x sin b + z cos b = -x */
    check_vec(v.location, -5 + 1, 2, 3);
    check_vec(v.direction, 1, 0, 0);
    check_vec(v.right, 0, 0, -1.33);
    check_vec(v.up, 0, 1, 0);
}

static void test_camera_errors(void) {
    scene_camera c;
    scene_camera_view v;
    bo_error err;
    scene_camera_defaults(&c);
    c.has_angle = true;
    c.angle = 180;
    bo_error_clear(&err);
    CHECK_EQ(scene_camera_resolve(&c, &v, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "angle");
    scene_camera_defaults(&c);
    c.has_look_at = true; /* look_at <0,0,0> = location */
    bo_error_clear(&err);
    CHECK_EQ(scene_camera_resolve(&c, &v, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "look_at");
}

/* rotate <a,b,c> is x, then y, then z, with p' = p*M. */
static void test_rotate_order(void) {
    double deg[3] = {90, 90, 0};
    mat4 m = mat4_rotate(deg);
    double p[3] = {0, 1, 0};
    mat4_apply_point(&m, p, p);
    /* x 90: (0,1,0) -> (0,0,1); then y 90: (0,0,1) -> (1,0,0). */
    check_vec(p, 1, 0, 0);
    double deg_z[3] = {0, 0, 90};
    m = mat4_rotate(deg_z);
    double q[3] = {1, 0, 0};
    mat4_apply_point(&m, q, q);
    check_vec(q, 0, 1, 0); /* x' = x cos c - y sin c, y' = x sin c + y cos c */
}

/* matrix <...> fills rows: the 4th row is the translation; a shear as in scene C. */
static void test_matrix_layout_and_inverse(void) {
    double v[12] = {1, 0, 0, 0.3, 1, 0, 0, 0, 1, 0, -1.2, 8};
    mat4 m = mat4_from_pov(v);
    double p[3] = {1, 2, 3};
    mat4_apply_point(&m, p, p);
    /* x' = x + 0.3 y, y' = y - 1.2, z' = z + 8 */
    check_vec(p, 1.6, 0.8, 11);
    mat4 inv;
    CHECK(mat4_invert(&m, &inv));
    mat4_apply_point(&inv, p, p);
    check_vec(p, 1, 2, 3);
    /* normals: the plane x = 0.3y stays perpendicular after the shear */
    double n[3] = {1, -0.3, 0}, e[3] = {0.3, 1, 0}, n2[3], e2[3];
    mat4_apply_normal(&inv, n, n2);
    mat4_apply_dir(&m, e, e2);
    CHECK_NEAR(n2[0] * e2[0] + n2[1] * e2[1] + n2[2] * e2[2], 0.0, TOL);
    double zero[3] = {0, 1, 1};
    mat4 s = mat4_scale(zero);
    CHECK(!mat4_invert(&s, &inv));
    CHECK(mat4_is_identity(&inv));
}

static void test_compose_order(void) {
    double sc[3] = {2, 2, 2}, tr[3] = {1, 0, 0};
    mat4 s = mat4_scale(sc), t = mat4_translate(tr);
    mat4 st = mat4_mul(&s, &t); /* scale then translate */
    double p[3] = {1, 0, 0};
    mat4_apply_point(&st, p, p);
    check_vec(p, 3, 0, 0);
    mat4 ts = mat4_mul(&t, &s); /* translate then scale */
    double q[3] = {1, 0, 0};
    mat4_apply_point(&ts, q, q);
    check_vec(q, 4, 0, 0);
}

static void test_material_defaults_and_dedupe(void) {
    scene *s = NULL;
    CHECK_OK(scene_create(&s, NULL), NULL);
    scene_material m;
    scene_material_defaults(&m);
    CHECK_DBL_EQ(m.roughness_inv, 20.0);
    CHECK_DBL_EQ(m.ambient[1], 0.1);
    CHECK_DBL_EQ(m.diffuse, 0.6);
    CHECK_DBL_EQ(m.phong_size, 40.0);
    CHECK_DBL_EQ(m.pigment[0], 0.0);
    uint32_t a = 99, b = 99, c = 99;
    CHECK_OK(scene_add_material(s, &m, &a, NULL), NULL);
    m.pigment[0] = 1;
    CHECK_OK(scene_add_material(s, &m, &b, NULL), NULL);
    for (int i = 0; i < 200; ++i) { /* forces rehashing */
        scene_material k = m;
        k.diffuse = i;
        uint32_t ki;
        CHECK_OK(scene_add_material(s, &k, &ki, NULL), NULL);
    }
    m.pigment[0] = 0;
    CHECK_OK(scene_add_material(s, &m, &c, NULL), NULL);
    CHECK_EQ(a, 0);
    CHECK_EQ(b, 1);
    CHECK_EQ(c, 0);
    CHECK_EQ(s->n_materials, 202);
    CHECK_DBL_EQ(s->ambient_light[0], 1.0);
    CHECK(!s->has_camera);
    scene_destroy(s);
}

/* Two instances of one mesh plus a plain triangle, flattened to world space. */
static void test_flatten(void) {
    scene *s = NULL;
    CHECK_OK(scene_create(&s, NULL), NULL);
    scene_material def;
    scene_material_defaults(&def);
    uint32_t mat = 0, mi = 0, ti = 0;
    CHECK_OK(scene_add_material(s, &def, &mat, NULL), NULL);
    scene_mesh m = {0};
    m.kind = SCENE_MESH_MESH2;
    m.n_vertices = 3;
    m.n_triangles = 1;
    m.positions = malloc(sizeof(float) * 9);
    m.indices = malloc(sizeof(uint32_t) * 3);
    m.tri_flags = calloc(1, 1);
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    memcpy(m.positions, pos, sizeof pos);
    for (uint32_t k = 0; k < 3; ++k) {
        m.indices[k] = k;
    }
    m.tri_flags[0] = SCENE_TRI_FLAT;
    CHECK_OK(scene_add_mesh(s, &m, &mi, NULL), NULL);
    CHECK(m.positions == NULL);
    scene_mesh t = {0};
    t.kind = SCENE_MESH_TRIANGLE;
    t.n_vertices = 3;
    t.n_triangles = 1;
    t.positions = malloc(sizeof(float) * 9);
    t.positions_f64 = malloc(sizeof(double) * 9);
    t.indices = malloc(sizeof(uint32_t) * 3);
    t.tri_flags = calloc(1, 1);
    for (int k = 0; k < 9; ++k) {
        t.positions_f64[k] = 0.1 * k + 1e-12; /* not representable in float */
        t.positions[k] = (float)t.positions_f64[k];
    }
    for (uint32_t k = 0; k < 3; ++k) {
        t.indices[k] = k;
    }
    t.tri_flags[0] = SCENE_TRI_FLAT;
    CHECK_OK(scene_add_mesh(s, &t, &ti, NULL), NULL);
    s->n_objects = 3;
    double tr[3] = {10, 0, 0};
    scene_instance a = {mi, mat, 0, false, mat4_identity()};
    scene_instance b = {mi, mat, 1, true, mat4_translate(tr)};
    scene_instance c = {ti, mat, 2, false, mat4_identity()};
    CHECK_OK(scene_add_instance(s, &a, NULL), NULL);
    CHECK_OK(scene_add_instance(s, &b, NULL), NULL);
    CHECK_OK(scene_add_instance(s, &c, NULL), NULL);
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_check(s, &err), &err);
    CHECK_EQ(scene_count_triangles(s), 3);
    mesh *flat = NULL;
    uint32_t owner[3] = {9, 9, 9};
    CHECK_OK(scene_flatten(s, &flat, owner, &err), &err);
    CHECK_EQ(mesh_n_triangles(flat), 3);
    float v0[3], v1[3], v2[3];
    mesh_triangle(flat, 1, v0, v1, v2);
    CHECK_DBL_EQ(v0[0], 10.0f);
    CHECK_DBL_EQ(v1[0], 11.0f);
    mesh_triangle(flat, 2, v0, v1, v2);
    CHECK_DBL_EQ(v2[2], (float)(0.8 + 1e-12));
    CHECK_EQ(owner[0], 0);
    CHECK_EQ(owner[1], 1);
    CHECK_EQ(owner[2], 2);
    mesh_destroy(flat);
    /* scene_check catches a broken reference */
    s->instances[1].material_idx = 7;
    bo_error_clear(&err);
    CHECK_EQ(scene_check(s, &err), BO_ERR_INVALID_ARG);
    CHECK_CONTAINS(err.message, "instance 1");
    scene_destroy(s);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_camera_defaults),
        BO_TEST(test_camera_angle),
        BO_TEST(test_camera_look_at_angle),
        BO_TEST(test_camera_sky_tilt),
        BO_TEST(test_camera_mirrored),
        BO_TEST(test_camera_no_look_at_keeps_vectors),
        BO_TEST(test_camera_sky_parallel),
        BO_TEST(test_camera_transform_last),
        BO_TEST(test_camera_errors),
        BO_TEST(test_rotate_order),
        BO_TEST(test_matrix_layout_and_inverse),
        BO_TEST(test_compose_order),
        BO_TEST(test_material_defaults_and_dedupe),
        BO_TEST(test_flatten),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
