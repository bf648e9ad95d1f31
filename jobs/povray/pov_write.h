/* Writing POV-Ray 3.7 scene text: the header every scene we write starts with, the
 * camera, lights, background, textures and mesh2 objects. Values are written so that
 * they read back exactly: floats (mesh data, which POV-Ray stores as float) with %.9g,
 * doubles with the shortest of %.15g to %.17g that round-trips. The writers do not
 * check the stream; whoever owns it checks it once at the end (job__file_atomic_commit
 * does). Private to the jobs module. */
#ifndef JOBS_POV_WRITE_H
#define JOBS_POV_WRITE_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

/* A texture: pigment rgb and the finish terms triangle scenes use. */
typedef struct pov__texture {
    double pigment[3];
    double ambient;
    double diffuse;
    double phong;      /* 0: not written */
    double specular;   /* 0: not written */
    double brilliance; /* 0: not written (POV-Ray's default is 1) */
} pov__texture;

/* A point light with the options the generators vary. */
typedef struct pov__light {
    double position[3];
    double colour[3];
    bool shadowless;
    double fade_distance; /* 0: no fade (then fade_power is not written either) */
    double fade_power;
} pov__light;

/* Triangle data for a mesh2 (borrowed). */
typedef struct pov__mesh2 {
    const float *positions; /* 3 * n_vertices */
    uint32_t n_vertices;
    const uint32_t *indices; /* 3 * n_triangles */
    uint32_t n_triangles;
    /* NULL, or 3 * n_vertices unit normals, one per vertex: then normal_indices is left
     * out and the face indices are reused, as POV-Ray allows. */
    const float *normals;
} pov__mesh2;

/* "#version 3.7;" and "global_settings { assumed_gamma 1.0 }" (linear output, as
 * references need; #version comes first, as POV-Ray wants), then "// <comment>" when
 * comment is not NULL (control characters become '?'). */
void pov__write_header(FILE *f, const char *comment);

/* "<x, y, z>", each the shortest decimal (15 to 17 digits) that reads back exactly. */
void pov__write_vector(FILE *f, const double v[3]);

/* A perspective camera at `location` looking at `look_at` with the horizontal field of
 * view `angle` (degrees) and `right x*width/height`, so the image is not stretched. */
void pov__write_camera_look_at(FILE *f, const double location[3], const double look_at[3],
                               double angle, uint32_t width, uint32_t height);

/* light_source { <position> color rgb <colour> } */
void pov__write_light(FILE *f, const double position[3], const double colour[3]);

/* light_source { <position> color rgb <colour> [shadowless] [fade_distance d fade_power p] } */
void pov__write_light_source(FILE *f, const pov__light *l);

/* One number, the shortest decimal (15 to 17 digits) that reads back exactly. */
void pov__write_number(FILE *f, double v);

/* background { color rgb <colour> } */
void pov__write_background(FILE *f, const double colour[3]);

/* texture { pigment { color rgb <...> } finish { ambient a diffuse d [phong p]
 * [specular s] [brilliance b] } } on one line, indented by `indent` spaces. */
void pov__write_texture(FILE *f, const pov__texture *t, int indent);

/* mesh2 { vertex_vectors, [normal_vectors,] face_indices, [texture], [modifiers] }, one
 * vector per line. `modifiers` (NULL for none) is written as given before the closing
 * brace, e.g. "no_shadow" or "translate <1, 0, 0>". A caller wanting a declaration
 * writes "#declare Name =" first. */
void pov__write_mesh2(FILE *f, const pov__mesh2 *m, const pov__texture *tex, const char *modifiers);

#endif
