/* One job from scene to report: the phases of job_pipeline.h in order, each timed and
 * marked run or skipped, limits and cancellation checked between phases and after every
 * optimizer batch, every artifact written under a temporary name and published whole. */
#include "compare_png.h"
#include "file_atomic.h"
#include "job_pipeline_internal.h"
#include "jobs/bvh_io.h"
#include "jobs/img.h"
#include "jobs/sha256.h"
#include "pov_convert.h"
#include "povray_ref.h"
#include "render_run.h"
#include "scene_load.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Share of the job's progress at the start of each phase (a rough guide for ETAs:
 * optimizing and the reference dominate most jobs). */
static const double phase_progress[PHASE_COUNT] = {0.00, 0.05, 0.10, 0.50, 0.55,
                                                   0.75, 0.80, 0.95, 0.98};

static const char *const phase_names[PHASE_COUNT] = {
    "parsing",  "building", "optimizing", "collapsing", "rendering",
    "encoding", "reference", "comparing", "reporting"};

/* Mesh import goes through assimp, whose error text is process-wide: one at a time. */
static pthread_mutex_t import_lock = PTHREAD_MUTEX_INITIALIZER;

const char *job__pipe_phase_name(pipe_phase_id id) {
    return (unsigned)id < PHASE_COUNT ? phase_names[id] : "?";
}

void job_pipeline_result_init(job_pipeline_result *res) {
    memset(res, 0, sizeof *res);
}

void job_pipeline_result_release(job_pipeline_result *res) {
    if (res == NULL) {
        return;
    }
    free(res->report_json);
    memset(res, 0, sizeof *res);
}

const char *job_pipeline_version_bvhopt(void) {
    return "bvhopt " BO_VERSION;
}

const char *job_pipeline_warm_up(void) {
    return img_library_version();
}

static bool canceled(pipe_state *ps) {
    if (!ps->canceled && ps->hooks != NULL && ps->hooks->cancel != NULL &&
        ps->hooks->cancel(ps->hooks->user)) {
        ps->canceled = true;
    }
    return ps->canceled;
}

static bool past_deadline(pipe_state *ps) {
    if (!ps->timed_out && ps->deadline > 0 && job__build_now_seconds() > ps->deadline) {
        ps->timed_out = true;
    }
    return ps->timed_out;
}

/* Between phases: cancellation first (the user's word wins), then the wall limit. */
static bo_status check_continue(pipe_state *ps, bo_error *err) {
    if (canceled(ps)) {
        return bo_error_set(err, BO_ERR_CANCELLED, "canceled during %s", ps->phase_now);
    }
    if (past_deadline(ps)) {
        return bo_error_set(err, BO_ERR_LIMIT, "wall-time limit of %g s passed during %s",
                            ps->spec->wall_seconds, ps->phase_now);
    }
    return BO_OK;
}

double job_pipeline_phase_progress(const char *phase) {
    for (int i = 0; phase != NULL && i < PHASE_COUNT; ++i) {
        if (strcmp(phase, phase_names[i]) == 0) {
            return phase_progress[i];
        }
    }
    return -1.0;
}

static void phase_begin(pipe_state *ps, pipe_phase_id id) {
    ps->phase_now = phase_names[id];
    if (ps->hooks != NULL && ps->hooks->phase != NULL) {
        ps->hooks->phase(ps->hooks->user, phase_names[id], phase_progress[id]);
    }
}

static void phase_run(pipe_state *ps, pipe_phase_id id, double t0) {
    ps->phases[id].state = PHASE_RUN;
    ps->phases[id].seconds = job__build_now_seconds() - t0;
}

static void phase_skip(pipe_state *ps, pipe_phase_id id, const char *reason) {
    ps->phases[id].state = PHASE_SKIPPED;
    (void)snprintf(ps->phases[id].reason, sizeof ps->phases[id].reason, "%s", reason);
}

static void out_path(const pipe_state *ps, const char *name, char *buf, size_t size) {
    (void)snprintf(buf, size, "%s/%s", ps->in->out_dir, name);
}

static bo_status hash_file(const char *path, char hex[65], int64_t *bytes, bo_error *err) {
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return bo_error_set(err, BO_ERR_IO, "cannot read '%s': %s", path, strerror(errno));
    }
    job_sha256 h;
    job_sha256_init(&h);
    unsigned char buf[65536];
    size_t n;
    int64_t total = 0;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) {
        job_sha256_update(&h, buf, n);
        total += (int64_t)n;
    }
    bool bad = ferror(f) != 0;
    (void)fclose(f); /* read-only */
    if (bad) {
        return bo_error_set(err, BO_ERR_IO, "cannot read '%s'", path);
    }
    job_sha256_final_hex(&h, hex);
    if (bytes != NULL) {
        *bytes = total;
    }
    return BO_OK;
}

/* Lists a published artifact with its size and hash. */
static bo_status add_artifact(pipe_state *ps, const char *name, bo_error *err) {
    job_pipeline_result *res = ps->res;
    if (res->n_artifacts >= JOB_PIPELINE_MAX_ARTIFACTS) {
        return bo_error_set(err, BO_ERR_INTERNAL, "too many artifacts");
    }
    job_pipeline_artifact *a = &res->artifacts[res->n_artifacts];
    (void)snprintf(a->name, sizeof a->name, "%s", name);
    out_path(ps, name, a->path, sizeof a->path);
    bo_status st = hash_file(a->path, a->sha256, &a->bytes, err);
    if (st == BO_OK) {
        res->n_artifacts++;
    }
    return st;
}

/* Image files are written by OpenImageIO, which picks the format from the extension:
 * the temp names keep it ("image.tmp.exr"), then each file is published as its name.
 * The image and its preview are written at once (img_write_exr_png). */
static bo_status write_images(pipe_state *ps, const float *rgb, bo_error *err) {
    static const char *const names[2] = {"image.exr", "preview.png"};
    char tmp[2][JOB_PIPELINE_PATH_SIZE + 16], path[JOB_PIPELINE_PATH_SIZE + 16];
    (void)snprintf(tmp[0], sizeof tmp[0], "%s/image.tmp.exr", ps->in->out_dir);
    (void)snprintf(tmp[1], sizeof tmp[1], "%s/preview.tmp.png", ps->in->out_dir);
    bo_status st = img_write_exr_png(tmp[0], tmp[1], rgb, ps->rc.width, ps->rc.height, err);
    for (int i = 0; i < 2; ++i) {
        if (st == BO_OK) {
            out_path(ps, names[i], path, sizeof path);
            st = job__file_atomic_publish(tmp[i], path, err);
        }
        if (st == BO_OK) {
            st = add_artifact(ps, names[i], err);
        } else {
            (void)remove(tmp[i]);
        }
    }
    return st;
}

static bo_status write_json(pipe_state *ps, const char *name, json_t *j, bo_error *err) {
    char *text = j != NULL ? json_dumps(j, JSON_INDENT(2) | JSON_PRESERVE_ORDER) : NULL;
    if (text == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "cannot build %s", name);
    }
    char path[JOB_PIPELINE_PATH_SIZE + 16];
    out_path(ps, name, path, sizeof path);
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(path, &f, err);
    if (st == BO_OK) {
        (void)fprintf(job__file_atomic_stream(f), "%s\n", text);
        st = job__file_atomic_commit(f, err);
    }
    if (st == BO_OK && strcmp(name, "report.json") == 0) {
        ps->res->report_json = text;
        text = NULL;
    }
    free(text);
    return st == BO_OK ? add_artifact(ps, name, err) : st;
}

/* A mesh file becomes a scene framed as `bvhopt convert` frames it, written next to the
 * artifacts so that POV-Ray renders the very same scene. */
static bo_status frame_mesh_scene(pipe_state *ps, bo_error *err) {
    mesh *m = NULL;
    (void)pthread_mutex_lock(&import_lock);
    bo_status st = job__scene_load_mesh(ps->in->scene_path, NULL, &m, err);
    (void)pthread_mutex_unlock(&import_lock);
    if (st != BO_OK) {
        return st;
    }
    out_path(ps, "scene.pov", ps->scene_path, sizeof ps->scene_path);
    pov__convert_options o;
    pov__convert_options_defaults(&o);
    o.width = ps->spec->width;
    o.height = ps->spec->height;
    job__file_atomic *f = NULL;
    st = job__file_atomic_open(ps->scene_path, &f, err);
    if (st == BO_OK) {
        st = pov__write_mesh_scene(job__file_atomic_stream(f), m, &o, NULL, err);
        st = st == BO_OK ? job__file_atomic_commit(f, err) : (job__file_atomic_abort(f), st);
    }
    mesh_destroy(m);
    return st;
}

static uint32_t count_shadow_lights(const scene *s) {
    uint32_t n = 0;
    for (uint32_t i = 0; i < s->n_lights; ++i) {
        n += s->lights[i].shadowless ? 0u : 1u;
    }
    return n;
}

static bo_status do_parse(pipe_state *ps, bo_error *err) {
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_PARSING);
    bo_status st = hash_file(ps->in->scene_path, ps->input_sha256, NULL, err);
    if (st == BO_OK && !job__path_is_pov(ps->in->scene_path)) {
        st = frame_mesh_scene(ps, err);
        (void)snprintf(ps->phases[PHASE_PARSING].reason, sizeof ps->phases[0].reason,
                       "mesh file framed as scene.pov");
    } else {
        (void)snprintf(ps->scene_path, sizeof ps->scene_path, "%s", ps->in->scene_path);
    }
    size_t n_lib = ps->in->n_include_dirs < JOB_MAX_LIBRARY_PATHS ? ps->in->n_include_dirs
                                                                   : JOB_MAX_LIBRARY_PATHS;
    for (size_t i = 0; i < n_lib; ++i) {
        ps->bspec.lib.dirs[i] = ps->in->include_dirs[i];
    }
    ps->bspec.lib.n = n_lib;
    ps->bspec.lib.confined = ps->in->confined;
    ps->bspec.path = ps->scene_path;
    if (st == BO_OK) {
        st = job__scene_load(ps->scene_path, &ps->bspec.lib, &ps->s, NULL, err);
        ps->scene_fault = st != BO_OK && err != NULL && job__scene_error_is_scene_fault(err);
    }
    if (st == BO_OK) {
        double t1 = job__build_now_seconds();
        st = scene_flatten(ps->s, &ps->build.mesh, NULL, err);
        ps->build.import_seconds = job__build_now_seconds() - t1;
    }
    if (st != BO_OK) {
        return st;
    }
    ps->build.n_degenerate = mesh_count_degenerate(ps->build.mesh);
    ps->n_shadow_lights = count_shadow_lights(ps->s);
    uint32_t n = mesh_n_triangles(ps->build.mesh);
    ps->res->triangles = n;
    phase_run(ps, PHASE_PARSING, t0);
    if (ps->in->limits.max_triangles > 0 && n > ps->in->limits.max_triangles) {
        return bo_error_set(err, BO_ERR_LIMIT, "the scene has %u triangles; this service "
                            "takes at most %u", n, ps->in->limits.max_triangles);
    }
    if (n == 0) {
        return bo_error_set(err, BO_ERR_INVALID_ARG, "%s: the scene has no triangles",
                            ps->scene_path);
    }
    return BO_OK;
}

/* The cost of the tree as it would be reported: collapsed when the spec collapses. */
static bo_status leaf_policy_cost(const pipe_state *ps, double *cost, bo_error *err) {
    if (!ps->spec->collapse) {
        *cost = bvh_cost_sah(ps->build.tree, &ps->spec->cost);
        return BO_OK;
    }
    bvh_collapse_config c;
    bvh_collapse_config_defaults(&c);
    c.max_leaf_size = ps->spec->max_leaf;
    c.cost = ps->spec->cost;
    return bvh_collapse_cost(ps->build.tree, &c, cost, err);
}

static bo_status do_build(pipe_state *ps, bo_error *err) {
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_BUILDING);
    bo_status st = job__build_tree(&ps->bspec, &ps->build, err);
    if (st == BO_OK) {
        bvh_stats_compute(ps->build.tree, &ps->stats_before);
        ps->cost_before_one_per_leaf = bvh_cost_sah(ps->build.tree, &ps->spec->cost);
        st = leaf_policy_cost(ps, &ps->cost_before_leaf_policy, err);
    }
    if (st == BO_OK) {
        phase_run(ps, PHASE_BUILDING, t0);
    }
    return st;
}

/* The optimizer's share of its phase done: by time when it has a time limit, else by
 * batches when it has a batch limit, else a guess that approaches the phase's end. */
static double optimize_fraction(const pipe_state *ps, uint32_t batch, double seconds) {
    const bvh_optimize_config *cfg = &ps->opt.cfg;
    double f = cfg->time_limit > 0 ? seconds / cfg->time_limit
               : cfg->max_batches > 0 ? (double)batch / cfg->max_batches
                                      : 1.0 - exp(-(double)batch / 200.0);
    return f < 0 ? 0 : f > 1 ? 1 : f;
}

/* Progress reports during the optimizer at most this often (each is a store write). */
#define PROGRESS_INTERVAL_SECONDS 0.25

static bool on_batch(void *user, uint32_t batch, double seconds, double cost) {
    pipe_state *ps = user;
    if (cost < ps->best_sample) {
        ps->best_sample = cost;
    }
    const job_pipeline_hooks *h = ps->hooks;
    if (h != NULL && h->sample != NULL) {
        h->sample(h->user, seconds, batch, cost, ps->best_sample);
    }
    double now = job__build_now_seconds();
    if (h != NULL && h->phase != NULL && now - ps->last_progress >= PROGRESS_INTERVAL_SECONDS) {
        ps->last_progress = now;
        double a = phase_progress[PHASE_OPTIMIZING], b = phase_progress[PHASE_COLLAPSING];
        h->phase(h->user, phase_names[PHASE_OPTIMIZING],
                 a + (b - a) * optimize_fraction(ps, batch, seconds));
    }
    return !canceled(ps) && !past_deadline(ps);
}

/* The sample of the job's rays, from the built tree (once per job). */
static bo_status make_judge(pipe_state *ps, bo_error *err) {
    if (ps->judge != NULL) {
        return BO_OK;
    }
    job__ray_judge_spec js = {ps->rc.width,       ps->rc.height,      8,
                              ps->rc.n_threads,   ps->spec->cost,     ps->spec->collapse,
                              ps->spec->max_leaf, ps->spec->objective};
    return job__ray_judge_create(ps->s, ps->build.mesh, ps->build.tree, &js, &ps->judge, err);
}

/* bvh_optimize with the judge's checkpoints, on a tree whose copy is kept as the
 * initial one; with the rays objective the cheapest checkpoint becomes the tree. */
static bo_status optimize_judged(pipe_state *ps, bo_error *err) {
    bo_status st = make_judge(ps, err);
    if (st == BO_OK) {
        st = bvh_clone(ps->build.tree, &ps->initial, err);
    }
    if (st != BO_OK) {
        return st;
    }
    job__ray_judge_attach(ps->judge, &ps->opt.cfg);
    st = job__optimize_tree(&ps->bspec, &ps->build, &ps->opt, err);
    if (st == BO_OK) {
        st = job__ray_judge_checkpoint_status(ps->judge, err);
    }
    if (st == BO_OK && job__ray_judge_take_best(ps->judge, &ps->build.tree)) {
        ps->kept_checkpoint = true;
        st = job__build_validate(&ps->build, "the ray-cost checkpoint", err);
    }
    return st;
}

static bo_status do_optimize(pipe_state *ps, bo_error *err) {
    const job_spec *sp = ps->spec;
    char why[200];
    if (!sp->optimize) {
        phase_skip(ps, PHASE_OPTIMIZING, "optimize is off in the job spec");
        return BO_OK;
    }
    if (sp->target_cost > 0 && ps->cost_before_leaf_policy <= sp->target_cost) {
        (void)snprintf(why, sizeof why, "the built tree's SAH cost %.6g already meets the "
                       "target cost %.6g", ps->cost_before_leaf_policy, sp->target_cost);
        phase_skip(ps, PHASE_OPTIMIZING, why);
        return BO_OK;
    }
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_OPTIMIZING);
    bvh_optimize_config *cfg = &ps->opt.cfg;
    cfg->select = sp->select;
    cfg->batch_fraction = sp->batch_fraction;
    cfg->converge_batches = sp->converge;
    cfg->seed = sp->seed;
    cfg->target_cost = sp->target_cost;
    cfg->max_batches = sp->max_batches;
    cfg->time_limit = sp->time_limit;
    if (ps->deadline > 0) {
        double left = ps->deadline - t0;
        left = left > 0.001 ? left : 0.001;
        cfg->time_limit = cfg->time_limit > 0 && cfg->time_limit < left ? cfg->time_limit : left;
    }
    cfg->progress = on_batch;
    cfg->progress_user = ps;
    bo_status st = optimize_judged(ps, err);
    if (st == BO_OK) {
        phase_run(ps, PHASE_OPTIMIZING, t0);
        (void)snprintf(
            ps->phases[PHASE_OPTIMIZING].reason, sizeof why, "stopped by %s; objective %s%s",
            bvh_stop_reason_name(ps->opt.result.stop_reason), job_objective_name(sp->objective),
            ps->kept_checkpoint ? ", an earlier checkpoint kept" : "");
    }
    return st;
}

static bo_status do_collapse(pipe_state *ps, bo_error *err) {
    if (!ps->spec->collapse) {
        phase_skip(ps, PHASE_COLLAPSING, "collapse is off in the job spec");
        job__build_measure(&ps->bspec, &ps->build);
        return BO_OK;
    }
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_COLLAPSING);
    bo_status st = job__build_collapse(&ps->bspec, &ps->build, err);
    if (st == BO_OK && ps->initial != NULL) {
        /* The built tree kept for the choice of tree is rendered in the same policy. */
        st = job__build_collapse_tree(&ps->bspec, ps->initial, err);
    }
    if (st == BO_OK) {
        /* With the rays objective the tree kept can be an earlier checkpoint: the
         * optimizer's "after" is the kept tree's cost. */
        if (ps->opt.trace != NULL) {
            job__optimize_measure(&ps->bspec, &ps->build, &ps->opt);
        } else {
            job__build_measure(&ps->bspec, &ps->build);
        }
        phase_run(ps, PHASE_COLLAPSING, t0);
    }
    return st;
}

/* Asked by the renderer after each block of the calling thread: a large render stops
 * within a block of a cancel or of the wall limit. */
static bool render_should_stop(void *user) {
    pipe_state *ps = user;
    return canceled(ps) || past_deadline(ps);
}

/* Never slower: prices both trees on the sample and returns the one to trace (ties go
 * to the optimized tree). Without optimizing, the one tree is priced for the report. */
static bo_status choose_tree(pipe_state *ps, const bvh_tree **tree, bo_error *err) {
    *tree = ps->build.tree;
    bo_status st = make_judge(ps, err);
    if (st != BO_OK || ps->initial == NULL) {
        return st; /* one tree: priced as it renders */
    }
    /* After optimizing, the checkpoints priced both trees already: the first is the built
     * tree and the last the one kept, each in the leaf policy. */
    ps->sah_initial = bvh_cost_sah(ps->initial, &ps->spec->cost);
    st = job__ray_judge_prices(ps->judge, &ps->ray_initial, &ps->ray_optimized, err);
    ps->priced_optimized = st == BO_OK;
    ps->used_initial = st == BO_OK && ps->ray_initial.total < ps->ray_optimized.total;
    *tree = ps->used_initial ? ps->initial : ps->build.tree;
    return st;
}

/* The tree the image was traced with. */
static const bvh_tree *traced_tree(const pipe_state *ps) {
    return ps->used_initial ? ps->initial : ps->build.tree;
}

static bo_status do_render(pipe_state *ps, bo_error *err) {
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_RENDERING);
    ps->rc.cancel = render_should_stop;
    ps->rc.cancel_user = ps;
    const bvh_tree *tree = NULL;
    bo_status st = choose_tree(ps, &tree, err);
    /* Without optimizing, the one tree is priced on the render's own flattened copy. */
    job__render_price price = {NULL, NULL, &ps->ray_optimized};
    if (st == BO_OK && ps->initial == NULL) {
        price.sample = job__ray_judge_sample(ps->judge);
        price.cost = job__ray_judge_cost(ps->judge);
    }
    if (st == BO_OK) {
        st = job__render_tree(ps->s, ps->build.mesh, tree, &ps->rc,
                              price.sample != NULL ? &price : NULL, &ps->img, &ps->rstats, err);
        ps->priced_optimized = ps->priced_optimized || (st == BO_OK && price.sample != NULL);
    }
    if (st == BO_OK) {
        phase_run(ps, PHASE_RENDERING, t0);
        ps->res->render_seconds = ps->rstats.trace_seconds;
        if (ps->n_shadow_lights == 0) {
            (void)snprintf(ps->phases[PHASE_RENDERING].reason, sizeof ps->phases[0].reason,
                           "primary rays only: no light casts shadows");
        }
    }
    return st;
}

/* artifacts.bvh_bin: the tree the image was traced with, as a tree file (jobs/bvh_io.h),
 * in the job's leaf policy and costs. */
static bo_status write_tree(pipe_state *ps, bo_error *err) {
    const job_spec *sp = ps->spec;
    bvh_file_meta meta;
    bvh_file_meta_defaults(&meta);
    meta.builder = (uint32_t)sp->builder;
    meta.n_bins = sp->builder == BVH_BUILDER_BINNED ? sp->bins : 0;
    meta.cost = sp->cost;
    meta.collapsed = sp->collapse;
    meta.max_leaf_size = sp->collapse ? sp->max_leaf : 1;
    meta.optimized = ps->opt.trace != NULL && !ps->used_initial;
    char path[JOB_PIPELINE_PATH_SIZE + 16];
    out_path(ps, "bvh.bin", path, sizeof path);
    bo_status st = job_bvh_write_file(path, traced_tree(ps), ps->build.mesh, &meta, err);
    return st == BO_OK ? add_artifact(ps, "bvh.bin", err) : st;
}

static bo_status do_encode(pipe_state *ps, bo_error *err) {
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_ENCODING);
    bo_status st = write_images(ps, ps->img, err);
    if (st == BO_OK && ps->spec->artifact_bvh) {
        st = write_tree(ps, err);
    }
    if (st == BO_OK) {
        phase_run(ps, PHASE_ENCODING, t0);
    }
    return st;
}

static bo_status do_reference(pipe_state *ps, bo_error *err) {
    if (!ps->spec->reference_povray) {
        phase_skip(ps, PHASE_REFERENCE, "no reference asked for (reference: none)");
        phase_skip(ps, PHASE_COMPARING, "no reference to compare with");
        return BO_OK;
    }
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_REFERENCE);
    char tmp[JOB_PIPELINE_PATH_SIZE + 16], path[JOB_PIPELINE_PATH_SIZE + 16];
    (void)snprintf(tmp, sizeof tmp, "%s/reference.tmp.exr", ps->in->out_dir);
    out_path(ps, "reference.exr", path, sizeof path);
    job__povray_options po;
    job__povray_options_defaults(&po);
    if (ps->in->povray != NULL) {
        po.program = ps->in->povray;
    }
    /* A cancel, a drain or the wall limit kills POV-Ray as they stop the renderer: the
     * wall limit then fails the job as "timeout" (job_pipeline_run), like any phase.
     * POV-Ray's own timeout stays, for when it comes first ("reference_failed"). */
    po.cancel = render_should_stop;
    po.user = ps;
    /* Its scratch files and pid file go with the job, where start-up finds what a
     * crash left. */
    char pid_file[JOB_PIPELINE_PATH_SIZE + 16];
    out_path(ps, "povray.pid", pid_file, sizeof pid_file);
    po.pid_file = pid_file;
    po.scratch_dir = ps->in->out_dir;
    bo_status st = job__povray_render(ps->scene_path, tmp, ps->rc.width, ps->rc.height, &po, err);
    if (st == BO_OK) {
        st = job__file_atomic_publish(tmp, path, err);
    } else {
        (void)remove(tmp);
    }
    st = st == BO_OK ? add_artifact(ps, "reference.exr", err) : st;
    if (st != BO_OK) {
        return st;
    }
    phase_run(ps, PHASE_REFERENCE, t0);
    return BO_OK;
}

static bo_status do_compare(pipe_state *ps, bo_error *err) {
    if (!ps->spec->reference_povray) {
        return BO_OK; /* marked skipped with the reference */
    }
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_COMPARING);
    char ref[JOB_PIPELINE_PATH_SIZE + 16], tmp[JOB_PIPELINE_PATH_SIZE + 16],
        path[JOB_PIPELINE_PATH_SIZE + 16];
    out_path(ps, "reference.exr", ref, sizeof ref);
    (void)snprintf(tmp, sizeof tmp, "%s/diff.tmp.exr", ps->in->out_dir);
    out_path(ps, "diff.exr", path, sizeof path);
    job__render_input in = {ps->s, ps->build.mesh, traced_tree(ps), &ps->rc};
    bo_status st = job__compare_reference_file(&in, ps->img, ref, tmp, ps->in->out_dir, &ps->cmp,
                                               &ps->ex, err);
    if (st == BO_OK) {
        st = job__file_atomic_publish(tmp, path, err);
    } else {
        (void)remove(tmp);
    }
    st = st == BO_OK ? add_artifact(ps, "diff.exr", err) : st;
    /* PNG copies of the reference and a heat map of the difference, for browsers. */
    st = st == BO_OK ? job__compare_write_pngs(ps->in->out_dir, err) : st;
    st = st == BO_OK ? add_artifact(ps, "reference.png", err) : st;
    st = st == BO_OK ? add_artifact(ps, "diff.png", err) : st;
    for (int c = JOB_PIXEL_ARTEFACT; c < JOB_PIXEL_CLASSES && st == BO_OK; ++c) {
        if (ps->ex.image_written[c]) {
            st = add_artifact(ps, job__explain_image_name((job__pixel_class)c), err);
        }
    }
    if (st == BO_OK) {
        ps->res->compared = true;
        ps->res->pass = ps->ex.pass;
        ps->res->mean_error = ps->cmp.mean_error;
        phase_run(ps, PHASE_COMPARING, t0);
    }
    return st;
}

static bo_status do_report(pipe_state *ps, bo_error *err) {
    double t0 = job__build_now_seconds();
    phase_begin(ps, PHASE_REPORTING);
    /* The reporting phase's own time cannot include writing the report it is in: it is
     * marked run with the time until the report is built. */
    json_t *conv = job__pipe_convergence(ps, 2000);
    bo_status st = write_json(ps, "convergence.json", conv, err);
    json_decref(conv);
    /* Everything but writing the report itself counts in the job's reported time. */
    phase_run(ps, PHASE_REPORTING, t0);
    ps->res->total_seconds = job__build_now_seconds() - ps->t_start;
    if (st == BO_OK) {
        json_t *rep = job__pipe_report(ps);
        st = write_json(ps, "report.json", rep, err);
        json_decref(rep);
    }
    return st;
}

typedef bo_status (*phase_fn)(pipe_state *ps, bo_error *err);

static const phase_fn phases[] = {do_parse,  do_build,     do_optimize, do_collapse, do_render,
                                  do_encode, do_reference, do_compare,  do_report};

static const char *fail_reason(const pipe_state *ps, bo_status st) {
    if (ps->canceled || st == BO_ERR_CANCELLED) {
        return "canceled";
    }
    if (ps->timed_out) {
        return "timeout";
    }
    if (ps->scene_fault) {
        return "parse_error";
    }
    switch (st) {
    case BO_ERR_PARSE:
        return "parse_error";
    case BO_ERR_LIMIT:
        return "limit";
    case BO_ERR_INVALID_ARG:
        return "invalid_scene";
    case BO_ERR_EXTERNAL:
        return "reference_failed";
    case BO_ERR_IO:
        return "io_error";
    case BO_ERR_NOMEM:
        return "out_of_memory";
    default:
        return "internal";
    }
}

static void pipe_init(pipe_state *ps, const job_pipeline_input *in, const job_pipeline_hooks *hooks,
                      job_pipeline_result *res) {
    memset(ps, 0, sizeof *ps);
    ps->in = in;
    ps->spec = in->spec;
    ps->hooks = hooks;
    ps->res = res;
    ps->t_start = job__build_now_seconds();
    ps->deadline = in->spec->wall_seconds > 0 ? ps->t_start + in->spec->wall_seconds : 0.0;
    ps->phase_now = phase_names[0];
    ps->best_sample = HUGE_VAL;
    ps->last_progress = ps->t_start;
    job__build_spec_defaults(&ps->bspec);
    ps->bspec.build.builder = in->spec->builder;
    ps->bspec.build.n_bins = in->spec->bins;
    ps->bspec.cost = in->spec->cost;
    ps->bspec.collapse = in->spec->collapse;
    ps->bspec.max_leaf_size = in->spec->collapse ? in->spec->max_leaf : 1;
    job__build_result_init(&ps->build);
    job__optimize_run_init(&ps->opt);
    render_config_defaults(&ps->rc);
    ps->rc.width = in->spec->width;
    ps->rc.height = in->spec->height;
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    uint32_t all = ncpu > 0 ? (uint32_t)(ncpu < 1024 ? ncpu : 1024) : 1;
    ps->rc.n_threads = in->spec->threads > 0 ? in->spec->threads : all;
    /* The build runs on the render's threads (the tree is the same for any count). */
    ps->bspec.build.n_threads = ps->rc.n_threads < 64 ? ps->rc.n_threads : 64;
    ps->rc.intersect =
        in->spec->intersect_povray ? RENDER_INTERSECT_POVRAY : RENDER_INTERSECT_WATERTIGHT;
}

static void pipe_release(pipe_state *ps) {
    job__ray_judge_destroy(ps->judge);
    bvh_destroy(ps->initial);
    job__explain_release(&ps->ex);
    free(ps->img);
    job__optimize_run_release(&ps->opt);
    job__build_result_release(&ps->build);
    scene_destroy(ps->s);
}

bo_status job_pipeline_run(const job_pipeline_input *in, const job_pipeline_hooks *hooks,
                           job_pipeline_result *res, bo_error *err) {
    job_pipeline_result_init(res);
    if (in == NULL || in->spec == NULL || in->scene_path == NULL || in->out_dir == NULL) {
        res->fail_reason = "internal";
        return bo_error_set(err, BO_ERR_INVALID_ARG, "job_pipeline_run: missing input");
    }
    uint64_t pixels = (uint64_t)in->spec->width * in->spec->height;
    if (in->limits.max_pixels > 0 && pixels > in->limits.max_pixels) {
        res->fail_reason = "limit";
        return bo_error_set(err, BO_ERR_LIMIT,
                            "the image of %u x %u has %llu pixels; this service renders at "
                            "most %llu",
                            in->spec->width, in->spec->height, (unsigned long long)pixels,
                            (unsigned long long)in->limits.max_pixels);
    }
    pipe_state *ps = malloc(sizeof *ps);
    if (ps == NULL) {
        res->fail_reason = "out_of_memory";
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory for the job");
    }
    /* The image module loads now, before the job's clock starts: its half second of
     * library loading belongs to no phase (a daemon has loaded it at start-up). */
    (void)job_pipeline_warm_up();
    pipe_init(ps, in, hooks, res);
    bo_status st = BO_OK;
    for (size_t i = 0; i < sizeof phases / sizeof phases[0] && st == BO_OK; ++i) {
        st = check_continue(ps, err);
        if (st == BO_OK) {
            st = phases[i](ps, err);
        }
        /* A wall-time stop inside the optimizer ends its run early; it fails the job
         * here rather than passing for a finished optimization. */
        if (st == BO_OK && (ps->canceled || ps->timed_out)) {
            st = check_continue(ps, err);
        }
    }
    if (st == BO_ERR_CANCELLED && ps->timed_out && !ps->canceled) {
        /* The renderer stopped for the wall limit: say so, not "canceled". */
        bo_error_clear(err);
        (void)bo_error_set(err, BO_ERR_LIMIT, "wall-time limit of %g s passed during %s",
                           in->spec->wall_seconds, ps->phase_now);
        st = BO_ERR_LIMIT;
    }
    if (st != BO_OK) {
        res->fail_reason = fail_reason(ps, st);
    } else {
        res->sah_cost_before = ps->cost_before_leaf_policy;
        res->sah_cost_after = ps->build.sah_cost;
    }
    pipe_release(ps);
    free(ps);
    return st;
}
