/* A mesh as a POV-Ray scene: weld, normals, framing, text. */
#include "pov_convert.h"

#include "mesh_weld.h"
#include "pov_write.h"

#include <math.h>
#include <string.h>

#define PI 3.14159265358979323846
/* Camera distance from the box centre, in box radii. */
#define CAMERA_DISTANCE 3.0
#define LIGHT_DISTANCE  4.0
#define FRAME_MARGIN    1.05

void pov__convert_options_defaults(pov__convert_options *o) {
    memset(o, 0, sizeof *o);
    o->width = 640;
    o->height = 480;
}

static void normalize3(double v[3]) {
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; ++k) {
        v[k] /= len;
    }
}

void pov__frame_box(const aabb *box, uint32_t width, uint32_t height, pov__framing *out) {
    double half[3], r2 = 0.0;
    aabb empty_box = {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
    if (aabb_is_empty(box)) {
        box = &empty_box;
    }
    for (int k = 0; k < 3; ++k) {
        out->look_at[k] = 0.5 * ((double)box->min[k] + (double)box->max[k]);
        half[k] = 0.5 * ((double)box->max[k] - (double)box->min[k]);
        r2 += half[k] * half[k];
    }
    double r = sqrt(r2);
    if (!(r > 0.0)) {
        r = 1.0; /* a point (or an empty box): frame a unit sphere around it */
    }
    double view[3] = {1.0, 1.0, -1.0}, light[3] = {-1.0, 2.0, -1.5};
    normalize3(view);
    normalize3(light);
    for (int k = 0; k < 3; ++k) {
        out->location[k] = out->look_at[k] + CAMERA_DISTANCE * r * view[k];
        out->light[k] = out->look_at[k] + LIGHT_DISTANCE * r * light[k];
    }
    /* The sphere subtends asin(1/3) from the camera; the image's half-width is
     * tan(angle/2) and its half-height tan(angle/2) * height / width (POV-Ray: up 1,
     * right width/height), so the smaller of the two must reach tan(asin(1/3)). */
    double s = tan(asin(1.0 / CAMERA_DISTANCE)) * FRAME_MARGIN;
    double aspect = (double)width / (double)height;
    out->angle = 2.0 * atan(s * (aspect > 1.0 ? aspect : 1.0)) * 180.0 / PI;
}

bo_status pov__write_mesh_scene(FILE *f, const mesh *m, const pov__convert_options *o,
                                pov__convert_stats *stats, bo_error *err) {
    job__welded_mesh w;
    bo_status st = job__mesh_weld(m, &w, err);
    if (st == BO_OK && o->normals) {
        st = job__welded_mesh_normals(&w, err);
    }
    if (st != BO_OK) {
        job__welded_mesh_release(&w);
        return st;
    }
    char comment[512];
    (void)snprintf(comment, sizeof comment,
                   "written by bvhopt convert%s%s: %u triangles, %u vertices%s",
                   o->source_name ? " from " : "", o->source_name ? o->source_name : "",
                   w.n_triangles, w.n_vertices, o->normals ? ", vertex normals" : "");
    pov__write_header(f, comment);
    aabb box = mesh_bounds(m);
    pov__framing fr;
    pov__frame_box(&box, o->width, o->height, &fr);
    pov__write_camera_look_at(f, fr.location, fr.look_at, fr.angle, o->width, o->height);
    const double white[3] = {1.0, 1.0, 1.0}, sky[3] = {0.1, 0.12, 0.15};
    pov__write_light(f, fr.light, white);
    pov__write_background(f, sky);
    pov__texture tex = {{0.8, 0.8, 0.8}, 0.1, 0.7, 0.0, 0.0, 0.0};
    pov__mesh2 m2 = {w.positions, w.n_vertices, w.indices, w.n_triangles, w.normals};
    pov__write_mesh2(f, &m2, &tex, NULL);
    if (stats) {
        stats->n_triangles = w.n_triangles;
        stats->n_vertices = w.n_vertices;
        stats->n_input_vertices = mesh_n_vertices(m);
    }
    job__welded_mesh_release(&w);
    return BO_OK;
}
