/* `bvhopt render --inspect X,Y`: the pixel's record (render_inspect_pixel) as text. */
#include "cli_internal.h"

static void print_light(const job_cli_io *io, uint32_t l, const render_light_probe *lp) {
    job__cli_print(io, "  light %u:  distance %.9g, cos %.9g: ", l, lp->dist, lp->cos_angle);
    if (!lp->lit_side) {
        job__cli_print(io, "the surface faces away, no light\n");
        return;
    }
    if (lp->blocked) {
        job__cli_print(io,
                       "blocked by object %u (instance %u, world triangle %u) at depth %.9g, "
                       "found by the %s\n",
                       lp->blocker_object, lp->blocker_instance, lp->blocker_triangle,
                       lp->blocker_depth, lp->by_cache ? "last-blocker cache" : "shadow ray");
        return;
    }
    job__cli_print(io, "%s\n", lp->shadowless ? "shadowless light" : "lit (nothing blocks)");
    job__cli_print(io,
                   "            diffuse <%.9g, %.9g, %.9g> phong <%.9g, %.9g, %.9g> specular "
                   "<%.9g, %.9g, %.9g>\n",
                   lp->diffuse[0], lp->diffuse[1], lp->diffuse[2], lp->phong[0], lp->phong[1],
                   lp->phong[2], lp->specular[0], lp->specular[1], lp->specular[2]);
}

void job__cli_print_probe(const job_cli_io *io, const render_pixel_probe *p) {
    job__cli_print(io, "inspect:    pixel (%u, %u): ray from <%.17g, %.17g, %.17g> along "
                       "<%.17g, %.17g, %.17g>\n",
                   p->x, p->y, p->origin[0], p->origin[1], p->origin[2], p->dir[0], p->dir[1],
                   p->dir[2]);
    if (!p->hit) {
        job__cli_print(io, "  no hit:   background\n");
    } else {
        job__cli_print(io,
                       "  hit:      object %u, instance %u, mesh %u triangle %u (world triangle "
                       "%u) at depth %.17g\n",
                       p->object, p->instance, p->mesh, p->mesh_triangle, p->triangle, p->depth);
        job__cli_print(io, "  point:    <%.17g, %.17g, %.17g>\n", p->point[0], p->point[1],
                       p->point[2]);
        job__cli_print(io, "  normal:   <%.9g, %.9g, %.9g> (%s); %u triangle%s at this depth%s\n",
                       p->normal[0], p->normal[1], p->normal[2],
                       p->smooth ? "interpolated vertex normals" : "face normal",
                       p->n_same_depth, p->n_same_depth == 1 ? "" : "s",
                       p->n_same_depth >= 2 ? ": a tie" : "");
        job__cli_print(io, "  ambient:  <%.9g, %.9g, %.9g>\n", p->ambient[0], p->ambient[1],
                       p->ambient[2]);
        for (uint32_t l = 0; l < p->n_lights; ++l) {
            print_light(io, l, &p->lights[l]);
        }
    }
    job__cli_print(io, "  colour:   <%.9g, %.9g, %.9g>\n", (double)p->rgb[0], (double)p->rgb[1],
                   (double)p->rgb[2]);
}
