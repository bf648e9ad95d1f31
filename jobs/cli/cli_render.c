/* `bvhopt render SCENE.pov -o OUT.exr ...`: parse, build (by default binned SAH, or
 * sweep SAH when optimizing; --builder chooses), optionally optimize (only when an
 * optimizer option is given), collapse when asked, render as POV-Ray does
 * (core/render.h), write OUT.exr and the OUT.png preview (OpenImageIO loads on a
 * background thread from the start, img_preload_async); with
 * --reference, render (POV-Ray) or read the reference, compare (section 9), write
 * diff.exr next to OUT and exit 1 on FAIL; --report writes the JSON report. When
 * optimizing, the initial tree renders the image too, and the two images must be
 * bit-identical ("identical" in the report). The progress line is in
 * cli_render_progress.c, the report and summary in cli_render_report.c. */
#include "cli_bvh.h"
#include "cli_interrupt.h"
#include "cli_render_internal.h"
#include "jobs/img.h"
#include "povray_ref.h"
#include "scene_load.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define CMD "render"

static int parse_render_options(int argc, char **argv, const job_cli_io *io, render_options *o) {
    job__build_spec_defaults(&o->spec);
    bvh_optimize_config_defaults(&o->opt_cfg);
    render_config_defaults(&o->rc);
    o->objective = JOB_OBJECTIVE_DEFAULT;
    o->sample_stride = 8;
    o->render_repeat = 0;
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    o->rc.n_threads = ncpu > 0 ? (uint32_t)(ncpu < 1024 ? ncpu : 1024) : 1;
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        const char *v = NULL;
        if (strcmp(arg, "--builder") == 0 || strncmp(arg, "--builder=", 10) == 0) {
            o->builder_given = true;
        }
        int rc = job__cli_build_option(CMD, argc, argv, &i, io, &o->spec, &o->flags);
        if (rc < 0) {
            rc = job__cli_optimizer_option(argc, argv, &i, io, &o->opt_cfg, &o->trace_path);
            if (rc == 0) {
                o->optimize = true;
            }
        }
        if (rc < 0) {
            rc = job__cli_tree_file_option(CMD, argc, argv, &i, io, "--bvh", &o->bvh_path);
        }
        if (rc >= 0) {
            if (rc != 0) {
                return rc;
            }
            continue;
        }
        bool is_w = job__cli_option(argc, argv, &i, "--width", &v);
        if (is_w || job__cli_option(argc, argv, &i, "--height", &v)) {
            uint32_t *dst = is_w ? &o->rc.width : &o->rc.height;
            if (!v || !job__cli_parse_u32(v, 1, 65536, dst)) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --%s must be an integer in 1..65536, got '%s'",
                                     is_w ? "width" : "height", v ? v : "");
            }
        } else if (job__cli_option(argc, argv, &i, "--threads", &v)) {
            if (!v || !job__cli_parse_u32(v, 1, 1024, &o->rc.n_threads)) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --threads must be an integer in 1..1024, got '%s'",
                                     v ? v : "");
            }
        } else if (job__cli_option(argc, argv, &i, "--intersect", &v)) {
            if (v != NULL && strcmp(v, "povray") == 0) {
                o->rc.intersect = RENDER_INTERSECT_POVRAY;
            } else if (v != NULL && strcmp(v, "watertight") == 0) {
                o->rc.intersect = RENDER_INTERSECT_WATERTIGHT;
            } else {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --intersect must be watertight or povray, got '%s'",
                                     v ? v : "");
            }
        } else if (job__cli_option(argc, argv, &i, "-o", &v) ||
                   job__cli_option(argc, argv, &i, "--output", &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": -o needs a file name");
            }
            o->out_path = v;
        } else if (job__cli_option(argc, argv, &i, "--reference", &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --reference needs 'povray' or an image file");
            }
            o->reference = v;
        } else if (job__cli_option(argc, argv, &i, "--inspect", &v)) {
            char tail = 0;
            unsigned x = 0, y = 0;
            if (!v || sscanf(v, "%u,%u%c", &x, &y, &tail) != 2) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --inspect needs X,Y (pixel column and row), got '%s'",
                                     v ? v : "");
            }
            o->inspect = true;
            o->inspect_x = x;
            o->inspect_y = y;
        } else if (job__cli_option(argc, argv, &i, "--objective", &v)) {
            if (!v || !job_objective_parse(v, &o->objective)) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --objective must be sah, sah-ep or rays, got '%s'",
                                     v ? v : "");
            }
        } else if (job__cli_option(argc, argv, &i, "--sample-stride", &v)) {
            if (!v || !job__cli_parse_u32(v, 1, 4096, &o->sample_stride)) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --sample-stride must be an integer in 1..4096, got "
                                         "'%s'",
                                     v ? v : "");
            }
        } else if (job__cli_option(argc, argv, &i, "--render-repeat", &v)) {
            if (!v || !job__cli_parse_u32(v, 1, 100, &o->render_repeat)) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                                     CMD ": --render-repeat must be an integer in 1..100, got "
                                         "'%s'",
                                     v ? v : "");
            }
        } else if (job__cli_option(argc, argv, &i, "--report", &v)) {
            if (!v || !*v) {
                return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": --report needs a file name");
            }
            o->report_path = v;
        } else if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            job__cli_print_usage(io, CMD);
            return JOB_CLI_EXIT_OK;
        } else if ((rc = job__cli_file_argument(CMD, io, arg, &o->spec.path)) >= 0) {
            return rc;
        }
    }
    if (!o->builder_given && !o->optimize) {
        /* A tree only to render: the binned SAH build takes about two thirds of the
         * sweep's time (crytek_sponza: 0.25 s against 0.38 s), traces within a few per
         * cent of it, and the image does not depend on the tree (core/render.h). So
         * --bins alone is accepted here too. */
        o->spec.build.builder = BVH_BUILDER_BINNED;
    }
    /* One render of each tree puts the first one 7.6% behind on an unchanged tree (median
     * of 7 runs, bench/results/render_timing.md); three in ABBA order take that out of
     * the median. */
    if (o->render_repeat == 0) {
        o->render_repeat = o->optimize ? 3 : 1;
    }
    /* The build runs on the render's threads (the tree is the same for any count). */
    o->spec.build.n_threads = o->rc.n_threads < 64 ? o->rc.n_threads : 64;
    int rc = job__cli_build_options_check(CMD, io, &o->spec, &o->flags);
    if (rc >= 0) {
        return rc;
    }
    if (!job__path_is_pov(o->spec.path)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": SCENE must be a .pov file, got '%s'",
                             o->spec.path);
    }
    if (o->out_path == NULL) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE, CMD ": -o OUT.exr is required");
    }
    if (o->inspect && (o->inspect_x >= o->rc.width || o->inspect_y >= o->rc.height)) {
        return job__cli_fail(io, JOB_CLI_EXIT_USAGE,
                             CMD ": --inspect %u,%u is outside the %u x %u image", o->inspect_x,
                             o->inspect_y, o->rc.width, o->rc.height);
    }
    if (o->bvh_path) {
        rc = job__cli_tree_file_conflicts(CMD, io, "--bvh", o->builder_given, o->flags.bins_set);
        /* Checked before the scene is parsed; its builder goes into the report. */
        rc = rc >= 0 ? rc : job__cli_tree_file_peek(io, o->bvh_path, &o->spec, &o->bvh_meta);
        if (rc >= 0) {
            return rc;
        }
    }
    return -1;
}

/* dst = path with its extension (if any, after the last '/') replaced by ext. */
static void with_extension(const char *path, const char *ext, char *dst, size_t size) {
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(path, '.');
    size_t stem =
        dot != NULL && (slash == NULL || dot > slash) ? (size_t)(dot - path) : strlen(path);
    snprintf(dst, size, "%.*s%s", (int)stem, path, ext);
}

/* dst = the folder of path joined with name; the folder alone when name is NULL. */
static void next_to(const char *path, const char *name, char *dst, size_t size) {
    const char *slash = strrchr(path, '/');
    if (slash == NULL) {
        snprintf(dst, size, "%s", name != NULL ? name : ".");
    } else if (name == NULL) {
        snprintf(dst, size, "%.*s", slash == path ? 1 : (int)(slash - path), path);
    } else {
        snprintf(dst, size, "%.*s/%s", (int)(slash - path), path, name);
    }
}

static bo_status render_tree(const render_options *o, render_outcome *out, const bvh_tree *tree,
                             const job__render_price *price, float **img, render_stats *stats,
                             bo_error *err) {
    render_progress *rp = out->progress;
    rp->render_start = job__build_now_seconds();
    job__cli_render_progress_draw(rp);
    bo_status st = job__render_tree(out->s, out->res.mesh, tree, &o->rc, price, img, stats, err);
    rp->render_seconds += job__build_now_seconds() - rp->render_start;
    rp->renders_done += 1;
    if (st == BO_ERR_CANCELLED && job__cli_interrupted()) {
        bo_error_clear(err);
        st = bo_error_set(err, BO_ERR_CANCELLED, "interrupted while rendering");
    }
    return st;
}

static bo_status compare_reference(const render_options *o, render_outcome *out, bo_error *err) {
    double t0 = job__build_now_seconds();
    const char *ref = o->reference;
    if (strcmp(ref, "povray") == 0) {
        with_extension(o->out_path, "_povray.exr", out->ref_path, sizeof out->ref_path);
        /* Ctrl-C kills POV-Ray's process group (it runs in a group of its own, which the
         * terminal's SIGINT does not reach). */
        job__povray_options po;
        job__povray_options_defaults(&po);
        po.cancel = job__cli_interrupt_cancel;
        bo_status st =
            job__povray_render(o->spec.path, out->ref_path, o->rc.width, o->rc.height, &po, err);
        if (st != BO_OK) {
            return st;
        }
        ref = out->ref_path;
    } else {
        snprintf(out->ref_path, sizeof out->ref_path, "%s", ref);
    }
    out->reference_seconds = job__build_now_seconds() - t0;
    t0 = job__build_now_seconds();
    next_to(o->out_path, "diff.exr", out->diff_path, sizeof out->diff_path);
    char dir[4200];
    next_to(o->out_path, NULL, dir, sizeof dir);
    job__render_input in = {out->s, out->res.mesh, out->res.tree, &o->rc};
    bo_status st = job__compare_reference_file(&in, out->img, ref, out->diff_path, dir, &out->cmp,
                                               &out->ex, err);
    out->compared = st == BO_OK;
    out->compare_seconds = job__build_now_seconds() - t0;
    return st;
}

/* Waits for the image module's background load: before a phase that runs on every core,
 * so that the load, which takes a core for about half a second, falls inside no timing
 * (it had made the first of two renders look up to 0.3 s slower). */
static void finish_preload(img_preload **preload) {
    img_preload_join(*preload);
    *preload = NULL;
}

/* --inspect: the pixel traced again on the rendered tree, with the record of its ray. */
static bo_status inspect_pixel(const render_options *o, render_outcome *out, bo_error *err) {
    render_scene *rs = NULL;
    bo_status st =
        render_scene_create(out->s, out->res.mesh, out->res.tree, &o->rc, &rs, NULL, err);
    if (st == BO_OK) {
        st = render_inspect_pixel(rs, &o->rc, o->inspect_x, o->inspect_y, &out->probe, err);
    }
    render_scene_destroy(rs);
    return st;
}

/* The sample of the job's rays, from the built tree: prices every tree after it. */
static bo_status make_judge(const render_options *o, render_outcome *out, bo_error *err) {
    job__ray_judge_spec js = {o->rc.width,           o->rc.height, o->sample_stride,
                              o->rc.n_threads,       o->spec.cost, o->spec.collapse,
                              o->spec.max_leaf_size, o->objective};
    return job__ray_judge_create(out->s, out->res.mesh, out->res.tree, &js, &out->judge, err);
}

/* Optimizes out->res.tree, a copy of the built tree kept as out->initial; the hook
 * prices each checkpoint; with the rays objective the cheapest checkpoint is kept. */
static bo_status optimize(const render_options *o, render_outcome *out, bo_error *err) {
    bo_status st = bvh_clone(out->res.tree, &out->initial, err);
    if (st != BO_OK) {
        return st;
    }
    out->run.cfg = o->opt_cfg;
    job__ray_judge_attach(out->judge, &out->run.cfg);
    out->progress->opt =
        (job__cli_optimize_progress){&out->progress->line, CMD " (optimizing)", &out->run};
    out->run.cfg.progress = job__cli_optimize_progress_fn;
    out->run.cfg.progress_user = &out->progress->opt;
    st = job__optimize_tree(&o->spec, &out->res, &out->run, err);
    out->run.interrupted = job__cli_interrupted();
    if (st == BO_OK && out->run.interrupted) {
        /* The optimizer stopped early; the renders after it would take long. */
        st = bo_error_set(err, BO_ERR_CANCELLED, "interrupted while optimizing");
    }
    if (st == BO_OK) {
        st = job__ray_judge_checkpoint_status(out->judge, err);
    }
    if (st == BO_OK && job__ray_judge_take_best(out->judge, &out->res.tree)) {
        out->took_checkpoint = true;
        st = job__build_validate(&out->res, "the ray-cost checkpoint", err);
    }
    if (st == BO_OK) {
        st = job__build_collapse_tree(&o->spec, out->initial, err);
    }
    if (st == BO_OK) {
        out->sah_initial = bvh_cost_sah(out->initial, &o->spec.cost);
        /* The checkpoints priced the built tree and the tree kept, in the leaf policy. */
        st = job__ray_judge_prices(out->judge, &out->ray_cost_initial, &out->ray_cost, err);
    }
    return st;
}

/* Renders the optimized tree and, when optimizing, the initial one, render_repeat
 * times each, in the order initial, optimized, optimized, initial, ... (so that
 * neither tree always goes first, and a busy spell of the machine falls on both); the
 * last render of each is kept with its counts, the times are the medians. */
static bo_status render_trees(const render_options *o, render_outcome *out, bo_error *err) {
    double t_opt[100], t_init[100], scratch[100];
    bo_status st = BO_OK;
    for (uint32_t r = 0; r < o->render_repeat && st == BO_OK; ++r) {
        for (int k = 0; k < 2 && st == BO_OK; ++k) {
            bool initial = (k == 0) == (r % 2 == 0);
            if (initial && o->optimize) {
                free(out->img_initial);
                out->img_initial = NULL;
                memset(&out->stats_initial, 0, sizeof out->stats_initial);
                st = render_tree(o, out, out->initial, NULL, &out->img_initial, &out->stats_initial,
                                 err);
                t_init[r] = out->stats_initial.trace_seconds;
            } else if (!initial) {
                free(out->img);
                out->img = NULL;
                memset(&out->stats, 0, sizeof out->stats);
                /* Without optimizing, the first render prices the one tree on its own
                 * flattened copy. */
                job__render_price price = {job__ray_judge_sample(out->judge),
                                           job__ray_judge_cost(out->judge), &out->ray_cost};
                st = render_tree(o, out, out->res.tree, !o->optimize && r == 0 ? &price : NULL,
                                 &out->img, &out->stats, err);
                t_opt[r] = out->stats.trace_seconds;
            }
        }
    }
    if (st == BO_OK) {
        out->render_median = job__build_median(t_opt, o->render_repeat, scratch);
        out->render_median_initial =
            o->optimize ? job__build_median(t_init, o->render_repeat, scratch) : 0.0;
    }
    return st;
}

static bo_status run_pipeline(const render_options *o, render_outcome *out, img_preload **preload,
                              bo_error *err) {
    bo_status st = job__cli_render_enter_phase(out->progress, "reading the scene", err);
    if (st != BO_OK) {
        return st;
    }
    double t0 = job__build_now_seconds();
    st = job__scene_load(o->spec.path, &o->spec.lib, &out->s, NULL, err);
    out->parse_seconds = job__build_now_seconds() - t0;
    if (st != BO_OK) {
        return st;
    }
    t0 = job__build_now_seconds();
    st = scene_flatten(out->s, &out->res.mesh, NULL, err);
    out->res.import_seconds = job__build_now_seconds() - t0;
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: ", o->spec.path);
        return st;
    }
    out->res.n_degenerate = mesh_count_degenerate(out->res.mesh);
    if ((st = job__cli_render_enter_phase(out->progress, "building the tree", err)) != BO_OK) {
        return st;
    }
    /* The build's threads would wait for the image module's load (img_preload_done):
     * while it runs, the build takes one core and the load the other. */
    job__build_spec spec = o->spec;
    if (!img_preload_done(*preload)) {
        spec.build.n_threads = 1;
    }
    /* --bvh: the stored tree in place of the build (one triangle per leaf to optimize). */
    st = o->bvh_path ? job__cli_tree_file_load(o->bvh_path, &out->res, o->optimize, err)
                     : job__build_tree(&spec, &out->res, err);
    /* The sample's threads, like the optimizer's and the renderer's, start after the
     * load. */
    finish_preload(preload);
    if (st == BO_OK) {
        st = job__cli_render_enter_phase(out->progress, "sampling the job's rays", err);
    }
    if (st == BO_OK) {
        st = make_judge(o, out, err);
    }
    if (st == BO_OK && o->optimize) {
        st = job__cli_render_enter_phase(out->progress, "optimizing", err);
    }
    if (st == BO_OK && o->optimize) {
        st = optimize(o, out, err);
    }
    if (st == BO_OK) {
        st = job__build_collapse(&o->spec, &out->res, err);
    }
    if (st != BO_OK) {
        return st;
    }
    if (o->optimize) {
        job__optimize_measure(&o->spec, &out->res, &out->run);
    } else {
        job__build_measure(&o->spec, &out->res);
    }
    out->progress->renders_total = o->render_repeat * (o->optimize ? 2u : 1u);
    if ((st = job__cli_render_enter_phase(out->progress, "rendering", err)) != BO_OK) {
        return st;
    }
    /* Without optimizing, the render prices the one tree (render_trees). */
    st = render_trees(o, out, err);
    if (st != BO_OK) {
        return st;
    }
    if (o->optimize) {
        size_t n = (size_t)o->rc.width * o->rc.height * 3 * sizeof(float);
        out->identical = memcmp(out->img, out->img_initial, n) == 0;
        /* Never slower: the tree the sample prices lower is the one a job traces; ties
         * go to the optimized tree. The images are the same either way. */
        out->used_initial = out->ray_cost_initial.total < out->ray_cost.total;
    }
    if ((st = job__cli_render_enter_phase(out->progress, "writing the image", err)) != BO_OK) {
        return st;
    }
    t0 = job__build_now_seconds();
    with_extension(o->out_path, ".png", out->png_path, sizeof out->png_path);
    st = img_write_exr_png(o->out_path, out->png_path,
                           out->used_initial ? out->img_initial : out->img, o->rc.width,
                           o->rc.height, err);
    out->write_seconds = job__build_now_seconds() - t0;
    if (st == BO_OK && o->reference != NULL) {
        st = job__cli_render_enter_phase(out->progress, "comparing with the reference", err);
    }
    if (st == BO_OK && o->reference != NULL) {
        st = compare_reference(o, out, err);
    }
    if (st == BO_OK && o->inspect) {
        st = inspect_pixel(o, out, err);
    }
    return st;
}

int job__cli_render(int argc, char **argv, const job_cli_io *io) {
    render_options o;
    memset(&o, 0, sizeof o);
    int rc = parse_render_options(argc, argv, io, &o);
    if (rc >= 0) {
        return rc;
    }
    render_outcome *out = calloc(1, sizeof *out);
    if (out == NULL) {
        return job__cli_fail(io, JOB_CLI_EXIT_INTERNAL, CMD ": out of memory");
    }
    job__build_result_init(&out->res);
    job__optimize_run_init(&out->run);
    /* OpenImageIO's ~260 libraries load on the other core while this one parses, builds
     * and prepares (measured on 2 cores: the 0.5 s load mostly hidden); if the thread
     * cannot start they load on the first write, as without it. */
    img_preload *preload = NULL;
    (void)img_preload_async(&preload, NULL);
    /* Ctrl-C stops the run at its next check (the optimizer's batch, the renderer's
     * block, POV-Ray, or between phases); the command then exits 130 having written no
     * image it had not finished. */
    render_progress rp;
    memset(&rp, 0, sizeof rp);
    job__cli_progress_start(&rp.line, io->err);
    out->progress = &rp;
    o.rc.cancel = job__cli_render_cancel;
    o.rc.cancel_user = &rp;
    job__cli_interrupt_install();
    bo_error err;
    bo_error_clear(&err);
    bo_status st = run_pipeline(&o, out, &preload, &err);
    img_preload_join(preload);
    bool interrupted = job__cli_interrupted();
    if (st == BO_OK && o.report_path != NULL) {
        st = job__cli_render_write_report(&o, out, &err);
        if (st != BO_OK) {
            bo_error_prefix(&err, "--report: ");
        }
    }
    job__cli_interrupt_restore();
    job__cli_progress_finish(&rp.line);
    if (interrupted && st != BO_OK) {
        rc = job__cli_fail(io, JOB__CLI_EXIT_INTERRUPTED, CMD ": %s",
                           st == BO_ERR_CANCELLED ? err.message : "interrupted");
    } else if (st != BO_OK) {
        rc = job__cli_fail_error(io, &err);
    } else {
        job__cli_render_print_summary(io, &o, out);
        rc = JOB_CLI_EXIT_OK;
        if (o.optimize && !out->identical) {
            rc = job__cli_fail(io, JOB_CLI_EXIT_INTERNAL,
                               CMD ": the initial and the optimized tree gave different images");
        } else if (out->compared && !out->ex.pass) {
            rc = job__cli_fail(io, JOB_CLI_EXIT_INPUT,
                               CMD ": FAIL against %s: %llu unexplained pixels > 0.004 (max %llu), "
                                   "%llu > 0.001 (max %llu), mean %.3g (max 1e-4)",
                               out->ref_path, (unsigned long long)out->ex.nfail,
                               (unsigned long long)out->cmp.allowed_fail,
                               (unsigned long long)out->ex.nwarn,
                               (unsigned long long)out->cmp.allowed_warn, out->ex.mean_error);
        }
        if (interrupted && rc == JOB_CLI_EXIT_OK) {
            rc = JOB__CLI_EXIT_INTERRUPTED; /* it finished, but the user asked to stop */
        }
    }
    job__explain_release(&out->ex);
    render_pixel_probe_release(&out->probe);
    free(out->img);
    free(out->img_initial);
    bvh_destroy(out->initial);
    job__ray_judge_destroy(out->judge);
    job__optimize_run_release(&out->run);
    job__build_result_release(&out->res);
    scene_destroy(out->s);
    free(out);
    return rc;
}
