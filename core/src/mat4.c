/* Row-vector 4x4 transforms, computed the way POV-Ray's matrices.cpp computes them. */
#include "core/mat4.h"

#include <math.h>
#include <string.h>

/* POV-Ray's M_PI_180: degrees are converted with this constant, not with pi/180
 * evaluated at run time, so rotations round like POV-Ray's. */
#define POV_PI_180 0.01745329251994329576

mat4 mat4_identity(void) {
    mat4 r;
    memset(&r, 0, sizeof r);
    for (int i = 0; i < 4; ++i) {
        r.m[i][i] = 1.0;
    }
    return r;
}

mat4 mat4_translate(const double v[3]) {
    mat4 r = mat4_identity();
    for (int k = 0; k < 3; ++k) {
        r.m[3][k] = v[k];
    }
    return r;
}

mat4 mat4_scale(const double v[3]) {
    mat4 r = mat4_identity();
    for (int k = 0; k < 3; ++k) {
        r.m[k][k] = v[k];
    }
    return r;
}

mat4 mat4_rotate(const double deg[3]) {
    double cx = cos(deg[0] * POV_PI_180), sx = sin(deg[0] * POV_PI_180);
    double cy = cos(deg[1] * POV_PI_180), sy = sin(deg[1] * POV_PI_180);
    double cz = cos(deg[2] * POV_PI_180), sz = sin(deg[2] * POV_PI_180);
    mat4 rx = mat4_identity(), ry = mat4_identity(), rz = mat4_identity();
    /* x: y' = y cos a - z sin a, z' = y sin a + z cos a (p' = p*M). */
    rx.m[1][1] = cx;
    rx.m[2][2] = cx;
    rx.m[1][2] = sx;
    rx.m[2][1] = -sx;
    /* y: x' = x cos b + z sin b, z' = -x sin b + z cos b. */
    ry.m[0][0] = cy;
    ry.m[2][2] = cy;
    ry.m[0][2] = -sy;
    ry.m[2][0] = sy;
    /* z: x' = x cos c - y sin c, y' = x sin c + y cos c. */
    rz.m[0][0] = cz;
    rz.m[1][1] = cz;
    rz.m[0][1] = sz;
    rz.m[1][0] = -sz;
    mat4 xy = mat4_mul(&rx, &ry);
    return mat4_mul(&xy, &rz);
}

mat4 mat4_from_pov(const double v[12]) {
    mat4 r = mat4_identity();
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 3; ++j) {
            r.m[i][j] = v[3 * i + j];
        }
    }
    return r;
}

mat4 mat4_mul(const mat4 *a, const mat4 *b) {
    mat4 r;
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            double s = 0.0;
            for (int k = 0; k < 4; ++k) {
                s += a->m[i][k] * b->m[k][j];
            }
            r.m[i][j] = s;
        }
    }
    return r;
}

bool mat4_invert(const mat4 *a, mat4 *out) {
    const double(*m)[4] = a->m;
    /* Cofactors of the 3x3 part; the translation row is handled separately. */
    double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    *out = mat4_identity();
    if (det == 0.0 || !isfinite(det)) {
        return false;
    }
    double inv_det = 1.0 / det;
    mat4 r = mat4_identity();
    r.m[0][0] = c00 * inv_det;
    r.m[1][0] = c01 * inv_det;
    r.m[2][0] = c02 * inv_det;
    r.m[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv_det;
    r.m[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv_det;
    r.m[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv_det;
    r.m[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv_det;
    r.m[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv_det;
    r.m[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv_det;
    /* Translation: -t * R^-1. */
    for (int j = 0; j < 3; ++j) {
        r.m[3][j] = -(m[3][0] * r.m[0][j] + m[3][1] * r.m[1][j] + m[3][2] * r.m[2][j]);
    }
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            if (!isfinite(r.m[i][j])) {
                return false;
            }
        }
    }
    *out = r;
    return true;
}

bool mat4_is_identity(const mat4 *a) {
    mat4 id = mat4_identity();
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            if (a->m[i][j] != id.m[i][j]) {
                return false;
            }
        }
    }
    return true;
}

void mat4_apply_point(const mat4 *a, const double p[3], double out[3]) {
    double r[3];
    for (int j = 0; j < 3; ++j) {
        r[j] = p[0] * a->m[0][j] + p[1] * a->m[1][j] + p[2] * a->m[2][j] + a->m[3][j];
    }
    memcpy(out, r, sizeof r);
}

void mat4_apply_dir(const mat4 *a, const double d[3], double out[3]) {
    double r[3];
    for (int j = 0; j < 3; ++j) {
        r[j] = d[0] * a->m[0][j] + d[1] * a->m[1][j] + d[2] * a->m[2][j];
    }
    memcpy(out, r, sizeof r);
}

void mat4_apply_normal(const mat4 *inverse, const double n[3], double out[3]) {
    double r[3];
    for (int j = 0; j < 3; ++j) {
        r[j] = n[0] * inverse->m[j][0] + n[1] * inverse->m[j][1] + n[2] * inverse->m[j][2];
    }
    memcpy(out, r, sizeof r);
}
