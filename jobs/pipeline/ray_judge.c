/* ray_judge.h: the sample, the pricing of trees in the leaf policy, and the optimizer's
 * checkpoint hook. */
#include "ray_judge.h"

#include "build_run.h"
#include "core/collapse.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct job__ray_judge {
    job__ray_judge_spec spec;
    const mesh *world;
    ray_sample *sample;
    bvh_end_points ends;
    double sample_seconds;
    uint32_t n_checkpoints;
    double checkpoint_seconds;
    bo_status ck_status; /* the first checkpoint failure */
    bo_error ck_err;
    /* RAYS: the checkpoint priced lowest so far (a copy, one primitive per leaf), and
     * whether it is the last one seen (then it is the tree the optimizer returns). */
    bvh_tree *best;
    ray_sample_cost best_cost;
    /* The prices of the first checkpoint (the start) and of the latest one (after the
     * run: the tree the optimizer returned), so that neither is priced twice. */
    ray_sample_cost first_cost, last_cost;
    double best_total;
    uint32_t best_batch;
    bool best_is_last;
    bool have_best;
};

bo_status job__ray_judge_create(const scene *s, const mesh *world, const bvh_tree *tree,
                                const job__ray_judge_spec *spec, job__ray_judge **out,
                                bo_error *err) {
    *out = NULL;
    job__ray_judge *j = calloc(1, sizeof *j);
    if (j == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the ray sample");
    }
    j->spec = *spec;
    j->world = world;
    j->best_total = (double)INFINITY;
    bo_error_clear(&j->ck_err);
    ray_sample_config rc;
    ray_sample_config_defaults(&rc);
    rc.width = spec->width;
    rc.height = spec->height;
    rc.stride = spec->stride;
    rc.n_threads = spec->n_threads;
    double t0 = job__build_now_seconds();
    bo_status st = ray_sample_create(s, world, tree, &rc, &j->sample, err);
    j->sample_seconds = job__build_now_seconds() - t0;
    if (st != BO_OK) {
        free(j);
        return st;
    }
    ray_sample_end_points(j->sample, &j->ends.xyz, &j->ends.weight, &j->ends.n);
    *out = j;
    return BO_OK;
}

void job__ray_judge_destroy(job__ray_judge *j) {
    if (j == NULL) {
        return;
    }
    ray_sample_destroy(j->sample);
    bvh_destroy(j->best);
    free(j);
}

/* A checkpoint's price: its tree (one primitive per leaf) in the spec's leaf policy, a
 * collapsed copy when the spec collapses. */
static bo_status price(job__ray_judge *j, const bvh_tree *tree, ray_sample_cost *out,
                       bo_error *err) {
    if (!j->spec.collapse) {
        return ray_sample_cost_of(j->sample, tree, j->world, &j->spec.cost, 0, out, err);
    }
    bvh_tree *copy = NULL;
    bo_status st = bvh_clone(tree, &copy, err);
    if (st == BO_OK) {
        bvh_collapse_config cc;
        bvh_collapse_config_defaults(&cc);
        cc.max_leaf_size = j->spec.max_leaf;
        cc.cost = j->spec.cost;
        st = bvh_collapse(copy, &cc, err);
    }
    if (st == BO_OK) {
        st = ray_sample_cost_of(j->sample, copy, j->world, &j->spec.cost, 0, out, err);
    }
    bvh_destroy(copy);
    return st;
}

/* RAYS: keeps a copy of a checkpoint that prices lower than every earlier one. */
static bo_status keep_if_best(job__ray_judge *j, const bvh_tree *tree, uint32_t batch,
                              const ray_sample_cost *c, bo_error *err) {
    double total = c->total;
    j->best_is_last = false;
    if (!(total < j->best_total)) {
        return BO_OK;
    }
    bvh_tree *copy = NULL;
    bo_status st = bvh_clone(tree, &copy, err);
    if (st != BO_OK) {
        return st;
    }
    bvh_destroy(j->best);
    j->best = copy;
    j->best_cost = *c;
    j->best_total = total;
    j->best_batch = batch;
    j->best_is_last = true;
    j->have_best = true;
    return BO_OK;
}

static bool on_checkpoint(void *user, const bvh_tree *tree, uint32_t batch, double seconds,
                          double value[2]) {
    (void)seconds;
    job__ray_judge *j = user;
    double t0 = job__build_now_seconds();
    ray_sample_cost c;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = price(j, tree, &c, &err);
    if (st == BO_OK && j->spec.objective == JOB_OBJECTIVE_RAYS) {
        st = keep_if_best(j, tree, batch, &c, &err);
    }
    if (st == BO_OK) {
        if (j->n_checkpoints == 0) {
            j->first_cost = c;
        }
        j->last_cost = c;
    }
    j->checkpoint_seconds += job__build_now_seconds() - t0;
    j->n_checkpoints++;
    if (st != BO_OK) {
        if (j->ck_status == BO_OK) {
            j->ck_status = st;
            j->ck_err = err;
        }
        return false;
    }
    value[0] = c.primary;
    value[1] = c.n_shadow > 0 ? c.shadow : (double)NAN;
    return true;
}

void job__ray_judge_attach(job__ray_judge *j, bvh_optimize_config *cfg) {
    cfg->checkpoint = on_checkpoint;
    cfg->checkpoint_user = j;
    /* A sample whose rays all miss has no end points: the SAH alone is then the whole of
     * SAH-EP's measure. */
    if (j->spec.objective == JOB_OBJECTIVE_SAH_EP && j->ends.n > 0) {
        cfg->objective = BVH_OBJECTIVE_SAH_EP;
        cfg->end_points = &j->ends;
    }
}

bo_status job__ray_judge_checkpoint_status(const job__ray_judge *j, bo_error *err) {
    if (j->ck_status != BO_OK && err != NULL) {
        *err = j->ck_err;
    }
    return j->ck_status;
}

bool job__ray_judge_take_best(job__ray_judge *j, bvh_tree **tree) {
    if (j->spec.objective != JOB_OBJECTIVE_RAYS || !j->have_best || j->best_is_last) {
        return false;
    }
    j->last_cost = j->best_cost;
    bvh_destroy(*tree);
    *tree = j->best;
    j->best = NULL;
    j->have_best = false;
    return true;
}

bo_status job__ray_judge_prices(const job__ray_judge *j, ray_sample_cost *start,
                                ray_sample_cost *kept, bo_error *err) {
    if (j->n_checkpoints == 0) {
        return bo_error_set(err, BO_ERR_INTERNAL, "no optimizer checkpoint priced the trees");
    }
    *start = j->first_cost;
    *kept = j->last_cost;
    return BO_OK;
}

const ray_sample *job__ray_judge_sample(const job__ray_judge *j) {
    return j->sample;
}

const bvh_cost_params *job__ray_judge_cost(const job__ray_judge *j) {
    return &j->spec.cost;
}

double job__ray_judge_sample_seconds(const job__ray_judge *j) {
    return j->sample_seconds;
}

static bool put(json_t *o, const char *k, json_t *v) {
    return json_object_set_new(o, k, v) == 0;
}

json_t *job__ray_judge_json(const job__ray_judge *j) {
    json_t *o = json_object();
    bool ok = o != NULL;
    ok = ok && put(o, "stride", json_integer(j->spec.stride));
    ok = ok && put(o, "primary_rays", json_integer(ray_sample_primary_count(j->sample)));
    ok = ok && put(o, "hits", json_integer(ray_sample_hit_count(j->sample)));
    ok = ok && put(o, "shadow_rays", json_integer(ray_sample_shadow_count(j->sample)));
    ok = ok && put(o, "seconds", json_real(j->sample_seconds));
    ok = ok && put(o, "checkpoints", json_integer(j->n_checkpoints));
    ok = ok && put(o, "checkpoint_seconds", json_real(j->checkpoint_seconds));
    ok = ok && put(o, "objective", json_string(job_objective_name(j->spec.objective)));
    ok = ok && put(o, "best_checkpoint_batch",
                   j->spec.objective == JOB_OBJECTIVE_RAYS && isfinite(j->best_total)
                       ? json_integer(j->best_batch)
                       : json_null());
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

json_t *job__ray_cost_json(const ray_sample_cost *c) {
    json_t *o = json_object();
    bool ok = o != NULL;
    ok = ok && put(o, "primary", json_real(c->primary));
    ok = ok && put(o, "shadow", c->n_shadow > 0 ? json_real(c->shadow) : json_null());
    ok = ok && put(o, "total", json_real(c->total));
    ok = ok && put(o, "primary_nodes", json_integer((json_int_t)c->primary_nodes));
    ok = ok && put(o, "primary_triangles", json_integer((json_int_t)c->primary_tris));
    ok = ok && put(o, "shadow_nodes", json_integer((json_int_t)c->shadow_nodes));
    ok = ok && put(o, "shadow_triangles", json_integer((json_int_t)c->shadow_tris));
    ok = ok && put(o, "primary_rays", json_integer(c->n_primary));
    ok = ok && put(o, "shadow_rays", json_integer(c->n_shadow));
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}
