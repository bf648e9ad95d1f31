/* 4x4 affine transforms in POV-Ray's row-vector convention: a point p becomes p' = p*M,
 * the 4th row of M holds the translation, and "A then B" is the product A*B.
 *
 * Everything is double precision, like POV-Ray's TRANSFORM. The constructors reproduce
 * POV-Ray's Compute_*_Transform arithmetic (degrees times the same pi/180 constant), so
 * a transform written in a scene gives the matrix POV-Ray computes, to the last bit in
 * the common cases. */
#ifndef CORE_MAT4_H
#define CORE_MAT4_H

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mat4 {
    double m[4][4]; /* m[row][column] */
} mat4;

mat4 mat4_identity(void);
/* translate <v> */
mat4 mat4_translate(const double v[3]);
/* scale <v> (no zero check: the parser turns a zero factor into 1, as POV-Ray does) */
mat4 mat4_scale(const double v[3]);
/* rotate <deg>: about x by deg[0], then about y by deg[1], then about z by deg[2]. */
mat4 mat4_rotate(const double deg[3]);
/* matrix <v0..v11>: v fills rows 0..3, columns 0..2; column 3 is (0,0,0,1). */
mat4 mat4_from_pov(const double v[12]);
/* a then b: p*(a*b) = (p*a)*b. */
mat4 mat4_mul(const mat4 *a, const mat4 *b);
/* Inverse of an affine matrix (column 3 taken as (0,0,0,1)). Returns false, and sets
 * *out to the identity, when the determinant of the 3x3 part is exactly zero or the
 * inverse is not finite. No tolerance: callers decide what "nearly singular" means. */
bool mat4_invert(const mat4 *a, mat4 *out);
bool mat4_is_identity(const mat4 *a);

/* p*M with p = (x, y, z, 1). out may alias p. */
void mat4_apply_point(const mat4 *a, const double p[3], double out[3]);
/* d*M with d = (x, y, z, 0): directions, such as camera vectors. out may alias d. */
void mat4_apply_dir(const mat4 *a, const double d[3], double out[3]);
/* n*(inverse)^T: how a surface normal moves when the surface moves by M, given
 * inverse = M^-1. The result is not normalized. out may alias n. */
void mat4_apply_normal(const mat4 *inverse, const double n[3], double out[3]);

#ifdef __cplusplus
}
#endif

#endif
