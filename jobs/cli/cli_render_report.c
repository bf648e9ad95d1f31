/* `bvhopt render`'s report (--report, JSON) and its text summary
 * (cli_render_internal.h). */
#include "cli_bvh.h"
#include "cli_render_internal.h"
#include "file_atomic.h"
#include "json_put.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static json_t *optimize_json(const render_options *o, const render_outcome *out) {
    if (!o->optimize) {
        return json_string("skipped");
    }
    double a = out->render_median_initial, b = out->render_median;
    double used = out->used_initial ? a : b;
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "objective", json_string(job_objective_name(o->objective)));
    ok = ok && job__json_put(j, "sah_cost_before", json_real(out->run.sah_cost_before));
    ok = ok && job__json_put(j, "sah_cost_after", json_real(out->run.sah_cost_after));
    ok = ok &&
         job__json_put(j, "sah_reduction_pct", json_real(job__optimize_reduction_pct(&out->run)));
    ok = ok && job__json_put(j, "optimize_seconds", json_real(out->run.result.seconds));
    ok = ok && job__json_put(j, "batches", json_integer(out->run.result.batches));
    ok = ok && job__json_put(j, "stop_reason", json_string(job__optimize_stop_name(&out->run)));
    ok = ok && job__json_put(j, "kept_checkpoint", json_boolean(out->took_checkpoint));
    ok = ok && job__json_put(j, "render_repeat", json_integer(o->render_repeat));
    ok = ok && job__json_put(j, "render_seconds_initial", json_real(a));
    ok = ok && job__json_put(j, "render_seconds_optimized", json_real(b));
    /* The optimized tree against the initial one, and what the job gained with the tree
     * it traced. */
    ok = ok && job__json_put(j, "render_time_improvement_pct",
                             json_real(a > 0 ? 100.0 * (a - b) / a : 0.0));
    ok = ok && job__json_put(j, "render_time_improvement_used_pct",
                             json_real(a > 0 ? 100.0 * (a - used) / a : 0.0));
    ok = ok && job__json_put(j, "identical", json_boolean(out->identical));
    ok = ok && job__json_put(j, "rays_initial", job__render_stats_json(&out->stats_initial));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

/* One tree of "trees": its SAH cost, the sample's price and its render time. */
static json_t *tree_entry(double sah, const ray_sample_cost *c, double render_seconds) {
    json_t *j = json_object();
    bool ok = j != NULL;
    ok = ok && job__json_put(j, "sah_cost", json_real(sah));
    ok = ok && job__json_put(j, "ray_cost", job__ray_cost_json(c));
    ok = ok && job__json_put(j, "render_seconds", json_real(render_seconds));
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

/* {"initial": {...}|null, "optimized": {...}|null, "used": ...}: without optimizing
 * the one tree is "initial". */
static json_t *trees_json(const render_options *o, const render_outcome *out) {
    json_t *j = json_object();
    bool ok = j != NULL;
    if (o->optimize) {
        ok = ok && job__json_put(j, "initial",
                                 tree_entry(out->sah_initial, &out->ray_cost_initial,
                                            out->render_median_initial));
        ok = ok && job__json_put(j, "optimized",
                                 tree_entry(out->res.sah_cost, &out->ray_cost, out->render_median));
    } else {
        ok = ok && job__json_put(j, "initial",
                                 tree_entry(out->res.sah_cost, &out->ray_cost, out->render_median));
        ok = ok && job__json_put(j, "optimized", json_null());
    }
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

static const char *tree_used_reason(const render_options *o, const render_outcome *out, char *buf,
                                    size_t size) {
    if (!o->optimize) {
        snprintf(buf, size, "not optimized: the built tree");
    } else {
        snprintf(buf, size, "sampled ray cost %.6g (optimized) %s %.6g (initial)",
                 out->ray_cost.total, out->used_initial ? ">" : "<=", out->ray_cost_initial.total);
    }
    return buf;
}

static json_t *report_json(const render_options *o, const render_outcome *out) {
    const bvh_stats *t = &out->res.stats;
    json_t *j = json_object(), *tm = json_object(), *tree = json_object();
    bool ok = j != NULL && tm != NULL && tree != NULL;
    ok = ok && job__json_put(tm, "parse", json_real(out->parse_seconds));
    ok = ok && job__json_put(tm, "flatten", json_real(out->res.import_seconds));
    ok = ok && job__json_put(tm, "build", json_real(out->res.build_seconds));
    ok = ok && job__json_put(tm, "load", json_real(out->res.load_seconds));
    ok =
        ok && job__json_put(tm, "optimize", json_real(o->optimize ? out->run.result.seconds : 0.0));
    ok = ok && job__json_put(tm, "collapse", json_real(out->res.collapse_seconds));
    ok = ok && job__json_put(tm, "validate", json_real(out->res.validate_seconds));
    ok = ok && job__json_put(tm, "prepare", json_real(out->stats.prepare_seconds));
    ok = ok && job__json_put(tm, "render", json_real(out->render_median));
    ok = ok &&
         job__json_put(tm, "ray_sample",
                       json_real(out->judge ? job__ray_judge_sample_seconds(out->judge) : 0.0));
    ok = ok && job__json_put(tm, "write", json_real(out->write_seconds));
    ok = ok && job__json_put(tm, "reference", json_real(out->reference_seconds));
    ok = ok && job__json_put(tm, "compare", json_real(out->compare_seconds));
    const bvh_file_meta *file = o->bvh_path ? &o->bvh_meta : NULL;
    ok = ok &&
         job__json_put(tree, "builder", json_string(job__cli_tree_builder_name(&o->spec, file)));
    ok = ok && job__json_put(tree, "source", json_string(file ? "file" : "built"));
    /* Collapsed here (--collapse) or before it was stored: a stored collapsed tree is
     * traced as it is, with its multi-triangle leaves (max_leaf_size below). */
    ok = ok && job__json_put(tree, "collapsed",
                             json_boolean(o->spec.collapse || (file && file->collapsed)));
    ok = ok && job__json_put(tree, "nodes", json_integer(t->n_nodes));
    ok = ok && job__json_put(tree, "leaves", json_integer(t->n_leaves));
    ok = ok && job__json_put(tree, "depth", json_integer(t->depth));
    ok = ok && job__json_put(tree, "max_leaf_size", json_integer(t->max_leaf_size));
    ok = ok && job__json_put(tree, "sah_cost", json_real(out->res.sah_cost));
    ok = ok && job__json_put(j, "scene", json_string(o->spec.path));
    ok = ok && job__json_put(j, "output", json_string(o->out_path));
    ok = ok && job__json_put(j, "preview", json_string(out->png_path));
    ok = ok && job__json_put(j, "width", json_integer(o->rc.width));
    ok = ok && job__json_put(j, "height", json_integer(o->rc.height));
    ok = ok && job__json_put(j, "threads", json_integer(o->rc.n_threads));
    ok = ok &&
         job__json_put(
             j, "intersect",
             json_string(o->rc.intersect == RENDER_INTERSECT_POVRAY ? "povray" : "watertight"));
    ok = ok && job__json_put(j, "triangles", json_integer(mesh_n_triangles(out->res.mesh)));
    ok = ok && job__json_put(j, "degenerate", json_integer(out->res.n_degenerate));
    ok = ok && job__json_put(j, "lights", json_integer(out->s->n_lights));
    ok = ok && job__json_put(j, "timings", tm);
    tm = NULL;
    ok = ok && job__json_put(j, "tree", tree);
    tree = NULL;
    ok = ok && job__json_put(j, "rays", job__render_stats_json(&out->stats));
    ok = ok && job__json_put(j, "optimize", optimize_json(o, out));
    char why[200];
    ok = ok && job__json_put(j, "trees", trees_json(o, out));
    ok = ok &&
         job__json_put(j, "tree_used",
                       json_string(out->used_initial || !o->optimize ? "initial" : "optimized"));
    ok = ok && job__json_put(j, "tree_used_reason",
                             json_string(tree_used_reason(o, out, why, sizeof why)));
    ok = ok &&
         job__json_put(j, "ray_sample", out->judge ? job__ray_judge_json(out->judge) : json_null());
    ok = ok && job__json_put(j, "comparison",
                             out->compared ? job__compare_json(&out->cmp, &out->ex, out->ref_path,
                                                               out->diff_path)
                                           : json_null());
    ok = ok &&
         job__json_put(j, "inspect", o->inspect ? job__pixel_probe_json(&out->probe) : json_null());
    json_decref(tm);
    json_decref(tree);
    if (!ok) {
        json_decref(j);
        return NULL;
    }
    return j;
}

bo_status job__cli_render_write_report(const render_options *o, const render_outcome *out,
                                       bo_error *err) {
    json_t *j = report_json(o, out);
    char *text = j != NULL ? json_dumps(j, JSON_INDENT(2)) : NULL;
    json_decref(j);
    if (text == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot build the JSON report");
    }
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(o->report_path, &f, err);
    if (st == BO_OK) {
        (void)fprintf(job__file_atomic_stream(f), "%s\n", text);
        st = job__file_atomic_commit(f, err);
    }
    free(text);
    return st;
}

void job__cli_render_print_summary(const job_cli_io *io, const render_options *o,
                                   const render_outcome *out) {
    const render_stats *s = &out->stats;
    uint64_t all = job__render_total_rays(s);
    job__cli_print(io, "scene:      %s (%u triangles, %u lights)\n", o->spec.path,
                   mesh_n_triangles(out->res.mesh), out->s->n_lights);
    job__cli_print(io, "image:      %s and %s, %u x %u, %u threads\n", o->out_path, out->png_path,
                   o->rc.width, o->rc.height, o->rc.n_threads);
    job__cli_print(io, "rays:       %llu primary, %llu shadow, %llu cache tests; %.2f Mrays/s\n",
                   (unsigned long long)s->primary_rays, (unsigned long long)s->shadow_rays,
                   (unsigned long long)s->cache_tests,
                   s->trace_seconds > 0 ? 1e-6 * (double)all / s->trace_seconds : 0.0);
    job__cli_print(io, "time:       parse %.4f s, %s %.4f s, prepare %.4f s, render %.4f s\n",
                   out->parse_seconds, o->bvh_path ? "load" : "build",
                   o->bvh_path ? out->res.load_seconds : out->res.build_seconds, s->prepare_seconds,
                   s->trace_seconds);
    if (o->optimize) {
        job__cli_print_optimize_summary(io, &o->spec, &out->run);
        job__cli_print(io, "render:     initial tree %.4f s, optimized %.4f s, images %s\n",
                       out->render_median_initial, out->render_median,
                       out->identical ? "identical" : "DIFFERENT");
        job__cli_print(io,
                       "rays:       sampled cost initial %.4g, optimized %.4g (primary %.4g, "
                       "shadow %.4g): traced the %s tree\n",
                       out->ray_cost_initial.total, out->ray_cost.total, out->ray_cost.primary,
                       out->ray_cost.shadow, out->used_initial ? "initial" : "optimized");
    }
    if (out->compared) {
        const job__compare_result *c = &out->cmp;
        job__cli_print(io,
                       "compare:    %s vs %s: nfail %llu (max %llu), nwarn %llu (max %llu), "
                       "mean %.3g, rms %.3g, psnr %.2f, max %.4g at (%u, %u) channel %u: %s\n",
                       o->out_path, out->ref_path, (unsigned long long)c->nfail,
                       (unsigned long long)c->allowed_fail, (unsigned long long)c->nwarn,
                       (unsigned long long)c->allowed_warn, c->mean_error, c->rms_error,
                       isinf(c->psnr) ? 999.0 : c->psnr, c->max_error, c->max_x, c->max_y, c->max_c,
                       c->pass ? "PASS" : "FAIL");
        const job__explain *ex = &out->ex;
        job__cli_print(io,
                       "explained:  %llu pixels above 0.001: %llu POV-Ray precision artefacts%s, "
                       "%llu ties, %llu unexplained (%llu > 0.004); mean %.3g: %s\n",
                       (unsigned long long)ex->flagged,
                       (unsigned long long)ex->count[JOB_PIXEL_ARTEFACT],
                       ex->retraced ? "" : " (not re-traced: already POV-Ray's test)",
                       (unsigned long long)ex->count[JOB_PIXEL_TIE],
                       (unsigned long long)ex->count[JOB_PIXEL_UNEXPLAINED],
                       (unsigned long long)ex->nfail, ex->mean_error, ex->pass ? "PASS" : "FAIL");
        job__cli_print(io, "diff:       %s\n", out->diff_path);
    }
    if (o->inspect) {
        job__cli_print_probe(io, &out->probe);
    }
}
