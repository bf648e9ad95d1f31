/* The job report (report.json) and the convergence series (convergence.json). Files are
 * named, never given by server path: the report is served to users as it is. */
#include "job_pipeline_internal.h"
#include "jobs/img.h"
#include "json_put.h"
#include "povray_ref.h"
#include "render_run.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* A number, or null for NaN and infinities (JSON has neither). */
static json_t *num(double v) {
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *phases_json(const pipe_state *ps) {
    json_t *a = json_array();
    for (int i = 0; a != NULL && i < PHASE_COUNT; ++i) {
        const pipe_phase *p = &ps->phases[i];
        json_t *o = json_object();
        bool ok = o != NULL &&
                  job__json_put(o, "name", json_string(job__pipe_phase_name((pipe_phase_id)i)));
        const char *state = p->state == PHASE_RUN       ? "run"
                            : p->state == PHASE_SKIPPED ? "skipped"
                                                        : "not_reached";
        ok = ok && job__json_put(o, "status", json_string(state));
        if (p->state == PHASE_RUN) {
            ok = ok && job__json_put(o, "seconds", json_real(p->seconds));
        }
        if (p->reason[0] != '\0') {
            ok = ok && job__json_put(o, "reason", json_string(p->reason));
        }
        if (!ok || json_array_append_new(a, o) != 0) {
            json_decref(a);
            return NULL;
        }
    }
    return a;
}

static json_t *tree_json(const bvh_stats *t, double cost, double cost_one_per_leaf) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "sah_cost", num(cost));
    ok = ok && job__json_put(j, "sah_cost_one_per_leaf", num(cost_one_per_leaf));
    ok = ok && job__json_put(j, "nodes", json_integer(t->n_nodes));
    ok = ok && job__json_put(j, "leaves", json_integer(t->n_leaves));
    ok = ok && job__json_put(j, "depth", json_integer(t->depth));
    ok = ok && job__json_put(j, "max_leaf_size", json_integer(t->max_leaf_size));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static json_t *bvh_json(const pipe_state *ps) {
    char policy[64];
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "builder", json_string(bvh_builder_name(ps->spec->builder)));
    ok = ok && job__json_put(j, "ct", json_real(ps->spec->cost.ct));
    ok = ok && job__json_put(j, "ci", json_real(ps->spec->cost.ci));
    ok = ok &&
         job__json_put(j, "leaf_policy",
                       json_string(job__build_leaf_policy_text(&ps->bspec, policy, sizeof policy)));
    ok = ok && job__json_put(j, "build_seconds", json_real(ps->build.build_seconds));
    ok = ok && job__json_put(j, "before",
                             tree_json(&ps->stats_before, ps->cost_before_leaf_policy,
                                       ps->cost_before_one_per_leaf));
    double after_one = ps->opt.trace != NULL ? ps->opt.result.cost_after
                                             : ps->cost_before_one_per_leaf;
    ok =
        ok && job__json_put(j, "after", tree_json(&ps->build.stats, ps->build.sah_cost, after_one));
    double b = ps->cost_before_leaf_policy, a = ps->build.sah_cost;
    ok = ok && job__json_put(j, "reduction_pct", json_real(b > 0 ? 100.0 * (b - a) / b : 0.0));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

/* [[seconds, batch, cost, best_cost, collapsed_cost|null, ray_cost_primary|null,
 *   ray_cost_shadow|null], ...]: the ray costs at the checkpoints (ray_judge.h). */
static json_t *series_json(const pipe_state *ps, uint32_t max_points) {
    json_t *a = json_array();
    if (a == NULL || ps->opt.trace == NULL) {
        return a;
    }
    bvh_trace_point *pts = malloc((size_t)max_points * sizeof *pts);
    if (pts == NULL) {
        json_decref(a);
        return NULL;
    }
    uint32_t n = bvh_trace_decimate(ps->opt.trace, max_points, pts);
    bool ok = true;
    for (uint32_t i = 0; ok && i < n; ++i) {
        const bvh_trace_point *p = &pts[i];
        json_t *row =
            json_pack("[f,I,f,f,o,o,o]", p->seconds, (json_int_t)p->batch, p->cost, p->best_cost,
                      ps->spec->collapse ? num(p->collapsed_cost) : json_null(),
                      num(p->ray_cost_primary), num(p->ray_cost_shadow));
        ok = row != NULL && json_array_append_new(a, row) == 0;
    }
    free(pts);
    if (!ok) {
        json_decref(a);
        return NULL;
    }
    return a;
}

static json_t *optimizer_json(const pipe_state *ps) {
    if (ps->phases[PHASE_OPTIMIZING].state != PHASE_RUN) {
        return json_null();
    }
    const bvh_optimize_result *r = &ps->opt.result;
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "select", json_string(bvh_select_measure_name(ps->spec->select)));
    ok = ok && job__json_put(j, "objective", json_string(job_objective_name(ps->spec->objective)));
    ok = ok && job__json_put(j, "stop_reason", json_string(bvh_stop_reason_name(r->stop_reason)));
    ok = ok && job__json_put(j, "batches", json_integer(r->batches));
    ok = ok && job__json_put(j, "seconds", json_real(r->seconds));
    ok = ok && job__json_put(j, "wall_seconds", json_real(ps->opt.wall_seconds));
    ok = ok && job__json_put(j, "moves_tried", json_integer((json_int_t)r->moves_tried));
    ok = ok && job__json_put(j, "moves_kept", json_integer((json_int_t)r->moves_kept));
    ok = ok && job__json_put(j, "sah_cost_before", num(ps->opt.sah_cost_before));
    ok = ok && job__json_put(j, "sah_cost_after", num(ps->opt.sah_cost_after));
    ok = ok && job__json_put(j, "series_columns",
                             json_pack("[s,s,s,s,s,s,s]", "seconds", "batch", "cost", "best_cost",
                                       "collapsed_cost", "ray_cost_primary", "ray_cost_shadow"));
    ok = ok && job__json_put(j, "series", series_json(ps, 300));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

/* One tree of "rays.trees": SAH cost, sampled ray cost and, when it was the one
 * rendered, its render time (a job renders one tree: the other's is null). */
static json_t *ray_tree_json(double sah, const ray_sample_cost *c, bool rendered,
                             double render_seconds) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "sah_cost", num(sah));
    ok = ok && job__json_put(j, "ray_cost", job__ray_cost_json(c));
    ok = ok &&
         job__json_put(j, "render_seconds", rendered ? json_real(render_seconds) : json_null());
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

/* What the job's own rays say of the trees, and which one was traced. */
static json_t *rays_json(const pipe_state *ps) {
    if (ps->judge == NULL || !ps->priced_optimized) {
        return json_null();
    }
    bool opt = ps->initial != NULL;
    double t = ps->rstats.trace_seconds;
    json_t *trees = json_object(), *j = json_object();
    bool ok = j != NULL && trees != NULL;
    if (opt) {
        ok = ok &&
             job__json_put(trees, "initial",
                           ray_tree_json(ps->sah_initial, &ps->ray_initial, ps->used_initial, t));
        ok = ok && job__json_put(
                       trees, "optimized",
                       ray_tree_json(ps->build.sah_cost, &ps->ray_optimized, !ps->used_initial, t));
    } else {
        ok = ok && job__json_put(trees, "initial",
                                 ray_tree_json(ps->build.sah_cost, &ps->ray_optimized, true, t));
        ok = ok && job__json_put(trees, "optimized", json_null());
    }
    ok = ok && job__json_put(j, "sample", job__ray_judge_json(ps->judge));
    ok = ok && job__json_put(j, "trees", trees);
    trees = NULL;
    const char *used = opt && !ps->used_initial ? "optimized" : "initial";
    char why[200];
    if (!opt) {
        (void)snprintf(why, sizeof why, "not optimized: the built tree");
    } else {
        (void)snprintf(why, sizeof why,
                       "sampled ray cost %.6g (optimized) %s %.6g (initial) per sampled pixel",
                       ps->ray_optimized.total,
                       ps->used_initial ? ">" : "<=", ps->ray_initial.total);
    }
    ok = ok && job__json_put(j, "tree_used", json_string(used));
    ok = ok && job__json_put(j, "tree_used_reason", json_string(why));
    ok = ok && job__json_put(j, "kept_checkpoint", json_boolean(ps->kept_checkpoint));
    json_decref(trees);
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static json_t *render_json(const pipe_state *ps) {
    json_t *j = job__render_stats_json(&ps->rstats);
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "width", json_integer(ps->rc.width));
    ok = ok && job__json_put(j, "height", json_integer(ps->rc.height));
    ok = ok && job__json_put(j, "threads", json_integer(ps->rc.n_threads));
    ok = ok &&
         job__json_put(
             j, "intersect",
             json_string(ps->rc.intersect == RENDER_INTERSECT_POVRAY ? "povray" : "watertight"));
    ok = ok && job__json_put(j, "shadow_lights", json_integer(ps->n_shadow_lights));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

/* POV-Ray's version, asked once per process and only when a reference was rendered. */
static pthread_once_t povray_once = PTHREAD_ONCE_INIT;
static char povray_version[256];

static void ask_povray_version(void) {
    if (job__povray_version(NULL, povray_version, sizeof povray_version, NULL) != BO_OK) {
        (void)snprintf(povray_version, sizeof povray_version, "POV-Ray (version unknown)");
    }
}

static json_t *versions_json(const pipe_state *ps) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "bvhopt", json_string(job_pipeline_version_bvhopt()));
    ok = ok && job__json_put(j, "openimageio", json_string(img_library_version()));
    json_t *pov = json_null();
    if (ps->phases[PHASE_REFERENCE].state == PHASE_RUN) {
        /* A different program than PATH's "povray" is reported by its path only. */
        if (ps->in->povray == NULL) {
            (void)pthread_once(&povray_once, ask_povray_version);
            pov = json_string(povray_version);
        } else {
            pov = json_string(ps->in->povray);
        }
    }
    ok = ok && job__json_put(j, "povray", pov);
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static json_t *scene_json(const pipe_state *ps) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "name", json_string(ps->spec->scene));
    ok = ok && job__json_put(j, "sha256", json_string(ps->input_sha256));
    ok = ok && job__json_put(j, "triangles", json_integer(mesh_n_triangles(ps->build.mesh)));
    ok = ok && job__json_put(j, "degenerate_triangles", json_integer(ps->build.n_degenerate));
    ok = ok && job__json_put(j, "lights", json_integer(ps->s != NULL ? ps->s->n_lights : 0));
    ok = ok && job__json_put(j, "shadow_lights", json_integer(ps->n_shadow_lights));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

json_t *job__pipe_report(const pipe_state *ps) {
    char *spec_text = job_spec_to_json(ps->spec);
    json_t *spec = spec_text != NULL ? json_loads(spec_text, 0, NULL) : NULL;
    free(spec_text);
    json_t *j = json_object();
    bool ok = j != NULL && spec != NULL;
    ok = ok && job__json_put(j, "report_version", json_integer(1));
    ok = ok && job__json_put(j, "scene", scene_json(ps));
    ok = ok && job__json_put(j, "spec", spec);
    spec = NULL;
    ok = ok && job__json_put(j, "phases", phases_json(ps));
    ok = ok && job__json_put(j, "bvh", bvh_json(ps));
    ok = ok && job__json_put(j, "optimizer", optimizer_json(ps));
    ok = ok && job__json_put(j, "render", render_json(ps));
    ok = ok && job__json_put(j, "rays", rays_json(ps));
    bool cmp = ps->phases[PHASE_COMPARING].state == PHASE_RUN;
    ok = ok && job__json_put(j, "comparison",
                             cmp ? job__compare_json(&ps->cmp, &ps->ex, "reference.exr", "diff.exr")
                                 : json_null());
    ok = ok && job__json_put(j, "verdict",
                             json_string(cmp ? (ps->ex.pass ? "PASS" : "FAIL") : "not_compared"));
    ok = ok && job__json_put(j, "versions", versions_json(ps));
    ok = ok && job__json_put(j, "total_seconds", json_real(ps->res->total_seconds));
    json_decref(spec);
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

json_t *job__pipe_convergence(const pipe_state *ps, uint32_t max_points) {
    char policy[64];
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "ct", json_real(ps->spec->cost.ct));
    ok = ok && job__json_put(j, "ci", json_real(ps->spec->cost.ci));
    ok = ok &&
         job__json_put(j, "leaf_policy",
                       json_string(job__build_leaf_policy_text(&ps->bspec, policy, sizeof policy)));
    ok = ok && job__json_put(j, "columns",
                             json_pack("[s,s,s,s,s,s,s]", "seconds", "batch", "cost", "best_cost",
                                       "collapsed_cost", "ray_cost_primary", "ray_cost_shadow"));
    ok = ok && job__json_put(j, "points", series_json(ps, max_points));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}
