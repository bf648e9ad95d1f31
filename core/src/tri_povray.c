/* POV-Ray 3.7's triangle numerics, re-derived from docs/povray-rules.md sections 3 and 5
 * (POV-Ray's Mesh::Compute_Mesh_Triangle, compute_smooth_triangle, mesh_hash,
 * intersect_mesh_triangle, Smooth_Mesh_Normal; Triangle::Compute_Triangle, Intersect;
 * SmoothTriangle::Compute_Smooth_Triangle; MInvTransPoint / MInvTransDirection).
 *
 * Every sum is written in POV-Ray's order: dot products as (ax*bx + ay*by) + az*bz,
 * lengths as sqrt((x*x + y*y) + z*z), normalization as a multiply by 1.0/len (the
 * 3.7.0 VInverseScaleEq; later 3.7 copies divide, rules section 9). Float steps stay
 * float where POV-Ray's operands are SNGL.
 *
 * Known gaps, because the scene model does not carry what POV-Ray computes from:
 * - mesh{}: POV-Ray sets a triangle up (normal, distance, dominant axis, swap, Perp) from
 *   the double corners it parsed; scene_mesh keeps only their floats, so the set-up here
 *   starts from the floats widened to double. The edge tests, which use the stored
 *   float corners in POV-Ray too, are unaffected; N and d differ at the float-rounding
 *   level of the corners.
 * - triangle / smooth_triangle: POV-Ray re-runs its set-up after each transform on the
 *   corners in the order its previous swap left them; the scene keeps the parsed order,
 *   so a transformed plain triangle whose earlier swap state differs gets its cross
 *   product from the other corner order (a 1-ulp difference in N).
 * - mesh{} vertex normals are merged by POV-Ray's normal hash too; the caller passes the
 *   scene's own normals to core__pov_tri_smooth_normal (a difference below 1e-10). */
#include "tri_povray.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* POV-Ray's build (SSE2, no FMA) rounds every product and sum separately; a fused
 * multiply-add (gcc's default in GNU C, clang's with -march=haswell) would not. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

/* ---- POV-Ray's vector arithmetic, in its operand order ------------------------------------ */

static double dot3(const double a[3], const double b[3]) {
    return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2];
}

static void sub3(const double a[3], const double b[3], double out[3]) {
    for (int k = 0; k < 3; ++k) {
        out[k] = a[k] - b[k];
    }
}

/* VCross(out, a, b) */
static void cross3(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static double length3(const double v[3]) {
    return sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]);
}

/* VInverseScaleEq: one reciprocal, three multiplies. */
static void inverse_scale3(double v[3], double len) {
    double s = 1.0 / len;
    for (int k = 0; k < 3; ++k) {
        v[k] *= s;
    }
}

/* max3_coordinate on absolute values: (x>y) ? ((x>z) ? X : Z) : ((y>z) ? Y : Z), so
 * ties go to Z, then to Y. */
static uint8_t max3_axis(const double v[3]) {
    double x = fabs(v[0]), y = fabs(v[1]), z = fabs(v[2]);
    if (x > y) {
        return x > z ? POV_TRI_X : POV_TRI_Z;
    }
    return y > z ? POV_TRI_Y : POV_TRI_Z;
}

/* The two coordinates kept by the projection that drops each dominant axis: the
 * (s, t) of POV-Ray's edge tests. */
static const uint8_t proj_a[3] = {1, 0, 0};
static const uint8_t proj_b[3] = {2, 2, 1};

/* The P1/P2 swap test of both set-ups (rule 3.2.4), on the set-up corners q. (q is
 * read only here and in perp_*; ISO C11 cannot pass a double[3][3] as const.) */
static bool swap_needed(double q[3][3], uint8_t axis) {
    int a = proj_a[axis], b = proj_b[axis];
    return (q[1][a] - q[2][a]) * (q[1][b] - q[0][b]) < (q[1][b] - q[2][b]) * (q[1][a] - q[0][a]);
}

static void swap_p1_p2(double q[3][3], pov_tri *t) {
    for (int k = 0; k < 3; ++k) {
        double v = q[0][k];
        q[0][k] = q[1][k];
        q[1][k] = v;
    }
    uint8_t c = t->corner[0];
    t->corner[0] = t->corner[1];
    t->corner[1] = c;
}

/* ---- the smooth-normal helper Perp (compute_smooth_triangle) ------------------------------- */

/* The double part shared by both kinds: vAxis, VTemp2 = P1 - P3, and the unnormalized
 * Perp = (P2 - P3)^ * ((P1 - P3).(P2 - P3)^) - (P1 - P3). */
static void perp_base(double q[3][3], pov_tri *t, double perp[3], double vtemp2[3]) {
    double p3_p2[3], vtemp1[3];
    sub3(q[2], q[1], p3_p2);
    t->v_axis = max3_axis(p3_p2);
    sub3(q[1], q[2], vtemp1);
    inverse_scale3(vtemp1, length3(vtemp1));
    sub3(q[0], q[2], vtemp2);
    double proj = dot3(vtemp2, vtemp1);
    for (int k = 0; k < 3; ++k) {
        vtemp1[k] *= proj;
    }
    sub3(vtemp1, vtemp2, perp);
}

/* A mesh's Perp is a SNGL_VECT: it is rounded to float, normalized with the float
 * VNormalize and scaled with the float VInverseScaleEq, whose factor is itself a float. */
static void perp_f32(double q[3][3], pov_tri *t) {
    double base[3], vtemp2[3];
    perp_base(q, t, base, vtemp2);
    float *perp = t->f32.perp;
    for (int k = 0; k < 3; ++k) {
        perp[k] = (float)base[k];
    }
    float len = sqrtf((perp[0] * perp[0] + perp[1] * perp[1]) + perp[2] * perp[2]);
    float inv = (float)(1.0 / (double)len);
    for (int k = 0; k < 3; ++k) {
        perp[k] *= inv;
    }
    double widened[3] = {(double)perp[0], (double)perp[1], (double)perp[2]};
    float k_den = (float)-dot3(vtemp2, widened);
    float inv_den = (float)(1.0 / (double)k_den);
    for (int k = 0; k < 3; ++k) {
        perp[k] *= inv_den;
    }
}

static void perp_f64(double q[3][3], pov_tri *t) {
    double *perp = t->f64.perp, vtemp2[3];
    perp_base(q, t, perp, vtemp2);
    inverse_scale3(perp, length3(perp));
    inverse_scale3(perp, -dot3(vtemp2, perp));
}

/* ---- mesh and mesh2 faces (Compute_Mesh_Triangle) ------------------------------------------ */

/* Sets up a mesh face from the corners q (double; swapped in place like POV-Ray's
 * P1, P2): d, axis, corner, perp and v_axis of t, and the double normal in nrm. A
 * zero-length cross product leaves t as Init_Mesh_Triangle does (d 0, axis X, perp 0)
 * and nrm as the raw cross product, which POV-Ray stores as the face normal. */
static void mesh_face_setup(double q[3][3], pov_tri *t, double nrm[3]) {
    double v1[3], v2[3];
    sub3(q[1], q[0], v1);
    sub3(q[2], q[0], v2);
    cross3(v2, v1, nrm);
    double len = length3(nrm);
    if (len == 0.0) {
        return;
    }
    inverse_scale3(nrm, len);
    /* Distance is a SNGL: the double dot product is rounded, then negated. */
    t->f32.d = -(float)dot3(nrm, q[0]);
    t->axis = max3_axis(nrm);
    if (swap_needed(q, t->axis)) {
        swap_p1_p2(q, t);
    }
    perp_f32(q, t);
}

static void init_record(pov_tri *t, uint8_t precision) {
    memset(t, 0, sizeof *t);
    t->precision = precision;
    t->axis = POV_TRI_X;
    t->v_axis = POV_TRI_X;
    for (uint8_t c = 0; c < 3; ++c) {
        t->corner[c] = c;
    }
}

static const float *corner_f32(const scene_mesh *m, uint32_t tri_idx, int c) {
    return m->positions + 3 * (size_t)m->indices[3 * (size_t)tri_idx + (size_t)c];
}

static void widen_corners(const scene_mesh *m, uint32_t tri_idx, double q[3][3]) {
    for (int c = 0; c < 3; ++c) {
        const float *v = corner_f32(m, tri_idx, c);
        for (int k = 0; k < 3; ++k) {
            q[c][k] = (double)v[k];
        }
    }
}

static void store_f32(float dst[3], const float src[3]) {
    for (int k = 0; k < 3; ++k) {
        dst[k] = src[k];
    }
}

static void round_f32(float dst[3], const double src[3]) {
    for (int k = 0; k < 3; ++k) {
        dst[k] = (float)src[k];
    }
}

/* mesh2: float vertices, face normals stored unmerged (rule 3.2.3). */
static void setup_mesh2(const scene_mesh *m, pov_tri *out) {
    for (uint32_t i = 0; i < m->n_triangles; ++i) {
        pov_tri *t = &out[i];
        init_record(t, POV_TRI_F32);
        double q[3][3], nrm[3];
        widen_corners(m, i, q);
        mesh_face_setup(q, t, nrm);
        round_f32(t->f32.n, nrm);
        for (int c = 0; c < 3; ++c) {
            store_f32(t->f32.p[c], corner_f32(m, i, t->corner[c]));
        }
    }
}

/* ---- mesh{}: POV-Ray's vertex and normal hashes (mesh_hash) -------------------------------- */

#define HASH_SIZE 1000u
#define HASH_NONE UINT32_MAX

typedef struct hash_entry {
    float p[3];
    uint32_t next;
} hash_entry;

/* One of POV-Ray's per-mesh tables: HASH_SIZE chains, newest entry first. */
typedef struct pov_hash {
    uint32_t head[HASH_SIZE];
    hash_entry *e;
    uint32_t n, cap;
} pov_hash;

static void hash_init(pov_hash *h) {
    for (uint32_t i = 0; i < HASH_SIZE; ++i) {
        h->head[i] = HASH_NONE;
    }
    h->e = NULL;
    h->n = h->cap = 0;
}

/* (int)x as POV-Ray's x86-64 build computes it (cvttsd2si): out of range and NaN give
 * INT_MIN. In C that conversion is undefined, so it is spelled out. */
static int x86_trunc_int(double x) {
    if (!(x > -2147483649.0 && x < 2147483648.0)) {
        return INT_MIN;
    }
    return (int)x;
}

static uint32_t hash_bucket(const float p[3]) {
    int h = x86_trunc_int(326.0 * (double)p[0]) ^ x86_trunc_int(694.7 * (double)p[1]) ^
            x86_trunc_int(1423.6 * (double)p[2]);
    return (uint32_t)h % HASH_SIZE;
}

static bool hash_match(const float a[3], const float b[3]) {
    for (int k = 0; k < 3; ++k) {
        float diff = a[k] - b[k]; /* a float difference: SNGL_VECT D = p->P - P */
        if (!((double)fabsf(diff) < POV_TRI_EPSILON)) {
            return false;
        }
    }
    return true;
}

static bo_status hash_grow(pov_hash *h, bo_error *err) {
    if (h->cap == HASH_NONE) {
        return bo_error_set(err, BO_ERR_LIMIT, "mesh: more than %u hashed vertices or normals",
                            HASH_NONE - 1u);
    }
    uint32_t cap = h->cap ? (h->cap > HASH_NONE / 2 ? HASH_NONE : 2 * h->cap) : 256u;
    hash_entry *e = realloc(h->e, sizeof *e * (size_t)cap);
    if (!e) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory (mesh hash of %u entries)", cap);
    }
    h->e = e;
    h->cap = cap;
    return BO_OK;
}

/* The stored value POV-Ray's mesh_hash gives for p: the first entry of p's bucket,
 * newest first, whose float difference from p is below 1e-10 in every component, or p
 * itself, which is then added. */
static bo_status hash_lookup(pov_hash *h, const float p[3], const float **stored /* out */,
                             bo_error *err) {
    uint32_t b = hash_bucket(p);
    for (uint32_t i = h->head[b]; i != HASH_NONE; i = h->e[i].next) {
        if (hash_match(h->e[i].p, p)) {
            *stored = h->e[i].p;
            return BO_OK;
        }
    }
    if (h->n == h->cap) {
        bo_status st = hash_grow(h, err);
        if (st != BO_OK) {
            return st;
        }
    }
    hash_entry *e = &h->e[h->n];
    store_f32(e->p, p);
    e->next = h->head[b];
    h->head[b] = h->n++;
    *stored = e->p;
    return BO_OK;
}

/* One mesh{} triangle in POV-Ray's parse order: its corners into the vertex hash; a
 * smooth triangle's three vertex normals into the normal hash; the set-up; the face
 * normal into the normal hash. The edge tests use the merged corners, the plane the
 * merged face normal with the triangle's own distance. */
static bo_status setup_mesh_triangle(const scene_mesh *m, uint32_t i, pov_hash *verts,
                                     pov_hash *norms, pov_tri *t, bo_error *err) {
    init_record(t, POV_TRI_F32);
    /* Copied at once: the next lookup may grow the table and move its entries. */
    float merged[3][3];
    const float *stored;
    for (int c = 0; c < 3; ++c) {
        bo_status st = hash_lookup(verts, corner_f32(m, i, c), &stored, err);
        if (st != BO_OK) {
            return st;
        }
        store_f32(merged[c], stored);
    }
    if (m->normals && !(m->tri_flags[i] & SCENE_TRI_FLAT)) {
        for (size_t c = 0; c < 3; ++c) {
            const float *vn = m->normals + 3 * (size_t)m->normal_indices[3 * (size_t)i + c];
            bo_status st = hash_lookup(norms, vn, &stored, err);
            if (st != BO_OK) {
                return st;
            }
        }
    }
    double q[3][3], nrm[3];
    widen_corners(m, i, q);
    mesh_face_setup(q, t, nrm);
    float fn[3];
    round_f32(fn, nrm);
    bo_status st = hash_lookup(norms, fn, &stored, err);
    if (st != BO_OK) {
        return st;
    }
    store_f32(t->f32.n, stored);
    for (int c = 0; c < 3; ++c) {
        store_f32(t->f32.p[c], merged[t->corner[c]]);
    }
    return BO_OK;
}

static bo_status setup_mesh(const scene_mesh *m, pov_tri *out, bo_error *err) {
    /* The tables are 4 KB each plus their entries: on the heap, not the stack. */
    pov_hash *h = malloc(2 * sizeof *h);
    if (!h) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory (mesh hash tables)");
    }
    hash_init(&h[0]);
    hash_init(&h[1]);
    bo_status st = BO_OK;
    for (uint32_t i = 0; i < m->n_triangles && st == BO_OK; ++i) {
        st = setup_mesh_triangle(m, i, &h[0], &h[1], &out[i], err);
    }
    free(h[1].e);
    free(h[0].e);
    free(h);
    return st;
}

/* ---- plain triangle and smooth_triangle (Triangle::Compute_Triangle) ----------------------- */

/* Compute_Smooth_Triangle's straddle test: the vertex normals must all lie strictly on
 * one side of the plane. */
static bool normals_one_side(const double nrm[3], const double *vn) {
    double x = dot3(nrm, vn), y = dot3(nrm, vn + 3), z = dot3(nrm, vn + 6);
    return (x < 0.0 && y < 0.0 && z < 0.0) || (x > 0.0 && y > 0.0 && z > 0.0);
}

static void setup_plain(const scene_mesh *m, pov_tri *t) {
    init_record(t, POV_TRI_F64);
    double q[3][3], v1[3], v2[3];
    memcpy(q, m->positions_f64, sizeof q);
    double *nrm = t->f64.n;
    sub3(q[0], q[1], v1);
    sub3(q[2], q[1], v2);
    cross3(v1, v2, nrm);
    double len = length3(nrm);
    if (len == 0.0 || (m->tri_flags[0] & SCENE_TRI_DEGENERATE)) {
        t->flags |= POV_TRI_DEGENERATE;
        return;
    }
    inverse_scale3(nrm, len);
    t->f64.d = -dot3(nrm, q[0]);
    t->axis = max3_axis(nrm);
    if (swap_needed(q, t->axis)) {
        swap_p1_p2(q, t);
    }
    memcpy(t->f64.p, q, sizeof q);
    if (m->kind == SCENE_MESH_SMOOTH_TRIANGLE) {
        perp_f64(q, t);
        if (!normals_one_side(nrm, m->normals_f64)) {
            t->flags |= POV_TRI_DEGENERATE;
        }
    }
}

/* ---- entry points --------------------------------------------------------------------------- */

bo_status core__pov_tri_setup_mesh(const scene_mesh *m, pov_tri *out, bo_error *err) {
    switch (m->kind) {
        case SCENE_MESH_MESH2:
            setup_mesh2(m, out);
            return BO_OK;
        case SCENE_MESH_MESH:
            return setup_mesh(m, out, err);
        case SCENE_MESH_TRIANGLE:
        case SCENE_MESH_SMOOTH_TRIANGLE:
            setup_plain(m, out);
            return BO_OK;
    }
    return bo_error_set(err, BO_ERR_INVALID_ARG, "unknown scene mesh kind %d", (int)m->kind);
}

/* The plane and corners as the double operands POV-Ray's test reads them (a float
 * widens exactly). */
static void load_plane(const pov_tri *t, double n[3], double *d) {
    for (int k = 0; k < 3; ++k) {
        n[k] = t->precision == POV_TRI_F32 ? (double)t->f32.n[k] : t->f64.n[k];
    }
    *d = t->precision == POV_TRI_F32 ? (double)t->f32.d : t->f64.d;
}

static void load_corners(const pov_tri *t, double p[3][3]) {
    for (int c = 0; c < 3; ++c) {
        for (int k = 0; k < 3; ++k) {
            p[c][k] = t->precision == POV_TRI_F32 ? (double)t->f32.p[c][k] : t->f64.p[c][k];
        }
    }
}

/* One edge test: true when (s, u) lies strictly outside the edge from f to e. */
static bool outside_edge(const double e[3], const double f[3], int a, int b, double s, double u) {
    return (e[a] - s) * (e[b] - f[b]) < (e[b] - u) * (e[a] - f[a]);
}

bool core__pov_tri_intersect(const pov_tri *t, const double org[3], const double dir[3],
                             double *depth) {
    if (t->flags & POV_TRI_DEGENERATE) {
        return false;
    }
    double n[3], d;
    load_plane(t, n, &d);
    double n_dot_dir = dot3(n, dir);
    if (fabs(n_dot_dir) < POV_TRI_EPSILON) {
        return false;
    }
    double dist = -(d + dot3(n, org)) / n_dot_dir;
    if (dist < POV_TRI_DEPTH_TOLERANCE || dist > POV_TRI_MAX_DISTANCE) {
        return false;
    }
    double p[3][3];
    load_corners(t, p);
    int a = proj_a[t->axis], b = proj_b[t->axis];
    double s = org[a] + dist * dir[a];
    double u = org[b] + dist * dir[b];
    if (outside_edge(p[1], p[0], a, b, s, u) || outside_edge(p[2], p[1], a, b, s, u) ||
        outside_edge(p[0], p[2], a, b, s, u)) {
        return false;
    }
    *depth = dist;
    return true;
}

void core__pov_ray_to_object(const mat4 *inverse, const double org[3], const double dir[3],
                             double obj_org[3], double obj_dir[3], double *len) {
    if (!inverse) {
        memcpy(obj_org, org, sizeof(double) * 3);
        memcpy(obj_dir, dir, sizeof(double) * 3);
        *len = 1.0;
        return;
    }
    const double(*m)[4] = inverse->m;
    for (int i = 0; i < 3; ++i) {
        obj_org[i] = ((org[0] * m[0][i] + org[1] * m[1][i]) + org[2] * m[2][i]) + m[3][i];
        obj_dir[i] = (dir[0] * m[0][i] + dir[1] * m[1][i]) + dir[2] * m[2][i];
    }
    *len = length3(obj_dir);
    inverse_scale3(obj_dir, *len);
}

static void load_perp(const pov_tri *t, double perp[3]) {
    for (int k = 0; k < 3; ++k) {
        perp[k] = t->precision == POV_TRI_F32 ? (double)t->f32.perp[k] : t->f64.perp[k];
    }
}

void core__pov_tri_smooth_normal(const pov_tri *t, const double n1[3], const double n2[3],
                                 const double n3[3], const double ip[3], double out[3]) {
    double p[3][3], perp[3], w[3];
    load_corners(t, p);
    load_perp(t, perp);
    sub3(ip, p[0], w);
    double u = dot3(w, perp);
    if (u < POV_TRI_EPSILON) {
        memcpy(out, n1, sizeof(double) * 3);
        return;
    }
    int k = t->v_axis;
    double v = (w[k] / u + p[0][k] - p[1][k]) / (p[2][k] - p[1][k]);
    for (int i = 0; i < 3; ++i) {
        out[i] = n1[i] + u * (n2[i] - n1[i] + v * (n3[i] - n2[i]));
    }
}

void core__pov_rayinfo(const double org[3], const double dir[3], pov_rayinfo *out) {
    for (int k = 0; k < 3; ++k) {
        out->num[k] = (float)org[k];
        out->nonzero[k] = dir[k] != 0.0;
        out->den[k] = out->nonzero[k] ? (float)(1.0 / dir[k]) : 0.0f;
        out->positive[k] = dir[k] > 0.0;
    }
}

bool core__pov_box_entry(const pov_rayinfo *ri, const float ll[3], const float len[3],
                         double *entry) {
    double dmin = -POV_TRI_BOUND_HUGE, dmax = POV_TRI_BOUND_HUGE;
    if (ri->nonzero[0]) {
        double q = (double)((ll[0] - ri->num[0]) * ri->den[0]);
        double w = (double)(len[0] * ri->den[0]);
        if (ri->positive[0]) {
            dmin = q;
            dmax = q + w;
            if (dmax < POV_TRI_EPSILON) {
                return false;
            }
        } else {
            dmax = q;
            if (dmax < POV_TRI_EPSILON) {
                return false;
            }
            dmin = q + w;
        }
        if (dmin > dmax) {
            return false;
        }
    } else if (ri->num[0] < ll[0] || ri->num[0] > len[0] + ll[0]) {
        return false;
    }
    for (int a = 1; a < 3; ++a) {
        if (!ri->nonzero[a]) {
            if (ri->num[a] < ll[a] || ri->num[a] > len[a] + ll[a]) {
                return false;
            }
            continue;
        }
        double q = (double)((ll[a] - ri->num[a]) * ri->den[a]);
        double w = (double)(len[a] * ri->den[a]);
        double tmin = ri->positive[a] ? q : q + w;
        double tmax = ri->positive[a] ? q + w : q;
        if (tmax < dmax) {
            if (tmax < POV_TRI_EPSILON) {
                return false;
            }
            if (tmin > dmin) {
                if (tmin > tmax) {
                    return false;
                }
                dmin = tmin;
            } else if (dmin > tmax) {
                return false;
            }
            dmax = tmax;
        } else if (tmin > dmin) {
            if (tmin > dmax) {
                return false;
            }
            dmin = tmin;
        }
    }
    *entry = dmin;
    return true;
}

bool core__pov_box_entered(const pov_rayinfo *ri, const float ll[3], const float len[3]) {
    double entry;
    return core__pov_box_entry(ri, ll, len, &entry);
}

void core__pov_tri_leaf_box(const pov_tri *t, float ll[3], float len[3]) {
    const float(*p)[3] = (const float(*)[3])t->f32.p;
    for (int k = 0; k < 3; ++k) {
        float lo = p[0][k], hi = p[0][k];
        for (int c = 1; c < 3; ++c) {
            lo = p[c][k] < lo ? p[c][k] : lo;
            hi = p[c][k] > hi ? p[c][k] : hi;
        }
        ll[k] = lo;
        len[k] = (float)((double)hi - (double)lo);
    }
}
