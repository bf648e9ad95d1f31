/* `bvhopt batch`: the scene list of DIR and one scene's run into a row, the same for the
 * in-process batch and for a Slurm task (cli_batch.h); and the small file helpers both
 * executors use. */
#include "build_run.h"
#include "cli_batch.h"
#include "file_atomic.h"
#include "jobs/job_pipeline.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

char *job__batch_path_join(const char *a, const char *b) {
    size_t na = strlen(a), nb = strlen(b);
    char *p = malloc(na + nb + 2);
    if (p != NULL) {
        (void)snprintf(p, na + nb + 2, "%s/%s", a, b);
    }
    return p;
}

/* mkdir that accepts an existing folder. */
static bo_status make_dir(const char *path, bo_error *err) {
    if (mkdir(path, 0777) == 0) {
        return BO_OK;
    }
    int e = errno;
    struct stat sb;
    if (e == EEXIST && stat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
        return BO_OK;
    }
    bo_status st = bo_error_set(err, BO_ERR_IO, "cannot create the folder '%s': %s", path,
                                e == EEXIST ? "a file of that name exists" : strerror(e));
    if (err) {
        err->saved_errno = e;
    }
    return st;
}

bo_status job__batch_make_dirs(const char *path, bo_error *err) {
    char *p = job__batch_path_join(path, "");
    if (p == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    bo_status st = BO_OK;
    for (char *s = p + 1; *s && st == BO_OK; ++s) {
        if (*s == '/') {
            *s = '\0';
            st = make_dir(p, err);
            *s = '/';
            while (s[1] == '/') {
                ++s;
            }
        }
    }
    free(p);
    return st;
}

static int compare_names(const void *a, const void *b) {
    return strcmp(*(char *const *)a, *(char *const *)b);
}

void job__batch_scenes_release(job__batch_scenes *scenes) {
    for (size_t k = 0; k < scenes->n; ++k) {
        free(scenes->names[k]);
    }
    free(scenes->names);
    memset(scenes, 0, sizeof *scenes);
}

/* Appends a copy of name. */
static bo_status push_name(job__batch_scenes *out, const char *name, bo_error *err) {
    if (out->n == out->cap) {
        size_t cap = out->cap ? 2 * out->cap : 32;
        char **names = realloc(out->names, cap * sizeof *names);
        if (names == NULL) {
            return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
        }
        out->names = names;
        out->cap = cap;
    }
    size_t n = strlen(name);
    out->names[out->n] = malloc(n + 1);
    if (out->names[out->n] == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory");
    }
    memcpy(out->names[out->n++], name, n + 1);
    return BO_OK;
}

/* The *.pov regular files of dir (no hidden ones), unsorted. */
static bo_status read_scene_dir(const char *dir, job__batch_scenes *out, bo_error *err) {
    DIR *d = opendir(dir);
    if (d == NULL) {
        return bo_error_set(err, BO_ERR_IO, "cannot open the folder '%s': %s", dir,
                            strerror(errno));
    }
    bo_status st = BO_OK;
    while (st == BO_OK) {
        errno = 0;
        const struct dirent *ent = readdir(d);
        if (ent == NULL) {
            break;
        }
        const char *name = ent->d_name;
        if (name[0] == '.' || strlen(name) <= 4 || !job__path_is_pov(name)) {
            continue;
        }
        char *path = job__batch_path_join(dir, name);
        struct stat sb;
        bool regular = path != NULL && stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
        free(path);
        if (regular) {
            st = push_name(out, name, err);
        }
    }
    if (st == BO_OK && errno != 0) {
        st = bo_error_set(err, BO_ERR_IO, "cannot read the folder '%s': %s", dir, strerror(errno));
    }
    if (st == BO_ERR_NOMEM) {
        bo_error_prefix(err, "listing '%s': ", dir);
    }
    (void)closedir(d);
    return st;
}

bo_status job__batch_list_scenes(const char *dir, job__batch_scenes *out, bo_error *err) {
    bo_status st = read_scene_dir(dir, out, err);
    if (st == BO_OK && out->n == 0) {
        st = bo_error_set(err, BO_ERR_NOT_FOUND, "no .pov scenes in '%s'", dir);
    }
    if (st == BO_OK) {
        qsort(out->names, out->n, sizeof *out->names, compare_names);
    }
    for (size_t k = 0; st == BO_OK && k < out->n; ++k) {
        size_t n = strlen(out->names[k]) - 4;
        char stem[JOB_BATCH_NAME_SIZE];
        (void)snprintf(stem, sizeof stem, "%.*s", (int)(n < sizeof stem ? n : sizeof stem - 1),
                       out->names[k]);
        st = n < sizeof stem ? job_batch_name_check(stem, err)
                             : bo_error_set(err, BO_ERR_INVALID_ARG, "scene name too long");
        if (st != BO_OK) {
            bo_error_prefix(err, "%s: ", dir);
        }
    }
    return st;
}

void job__batch_scene_stem(const char *file, char stem[JOB_BATCH_NAME_SIZE]) {
    size_t n = strlen(file);
    n = n >= 4 ? n - 4 : 0;
    (void)snprintf(stem, JOB_BATCH_NAME_SIZE, "%.*s", (int)n, file);
}

bo_status job__batch_read_file(const char *path, char **text, size_t *len, bo_error *err) {
    *text = NULL;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        int e = errno;
        bo_status st = bo_error_set(err, BO_ERR_IO, "cannot read '%s': %s", path, strerror(e));
        if (err) {
            err->saved_errno = e;
        }
        return st;
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    bo_status st =
        buf ? BO_OK : bo_error_set(err, BO_ERR_NOMEM, "out of memory reading '%s'", path);
    while (st == BO_OK) {
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap) {
            break;
        }
        char *bigger = realloc(buf, 2 * cap + 1);
        if (bigger == NULL) {
            st = bo_error_set(err, BO_ERR_NOMEM, "out of memory reading '%s'", path);
        } else {
            buf = bigger;
            cap *= 2;
        }
    }
    if (st == BO_OK && ferror(f)) {
        st = bo_error_set(err, BO_ERR_IO, "cannot read '%s': read error", path);
    }
    (void)fclose(f); /* read-only: nothing to lose */
    if (st != BO_OK) {
        free(buf);
        return st;
    }
    buf[n] = '\0';
    *text = buf;
    *len = n;
    return BO_OK;
}

bo_status job__batch_write_text(const char *path, const char *what, const char *text,
                                bo_error *err) {
    job__file_atomic *f = NULL;
    bo_status st = job__file_atomic_open(path, &f, err);
    if (st == BO_OK) {
        (void)fputs(text, job__file_atomic_stream(f)); /* checked by commit */
        st = job__file_atomic_commit(f, err);
    }
    if (st != BO_OK) {
        bo_error_prefix(err, "%s: ", what);
    }
    return st;
}

/* The result's numbers as a batch row needs them: finite and >= 0. */
static bool numbers_ok(const job_pipeline_result *res) {
    const double v[] = {res->sah_cost_before, res->sah_cost_after, res->render_seconds,
                        res->mean_error};
    for (size_t k = 0; k < sizeof v / sizeof v[0]; ++k) {
        if (!isfinite(v[k]) || v[k] < 0.0) {
            return false;
        }
    }
    return true;
}

/* The pipeline on scene_path into out_dir (created), res filled. */
static bo_status run_pipeline(const job__batch_options *o, const job_spec *spec,
                              const char *scene_path, const char *out_dir, job_pipeline_result *res,
                              bo_error *err) {
    bo_status st = make_dir(out_dir, err);
    if (st == BO_OK) {
        job_pipeline_input in;
        memset(&in, 0, sizeof in);
        in.spec = spec;
        in.scene_path = scene_path;
        in.include_dirs = o->lib.dirs;
        in.n_include_dirs = o->lib.n;
        in.confined = o->lib.confined;
        in.out_dir = out_dir;
        st = job_pipeline_run(&in, o->hooks, res, err);
    }
    if (st == BO_OK && !numbers_ok(res)) {
        st = bo_error_set(err, BO_ERR_INTERNAL,
                          "the pipeline reported a cost, time or error that is negative or not "
                          "finite");
    }
    return st;
}

void job__batch_run_scene(const job__batch_options *o, const char *file, job_batch_row *row) {
    memset(row, 0, sizeof *row);
    job__batch_scene_stem(file, row->name);
    job_spec spec = o->spec;
    if (job_spec_scene_name_is_valid(row->name)) { /* then it fits: at most 64 bytes */
        memcpy(spec.scene, row->name, strlen(row->name) + 1);
    }
    char *scene_path = job__batch_path_join(o->dir, file);
    char *out_dir = job__batch_path_join(o->out_dir, row->name);
    job_pipeline_result *res = calloc(1, sizeof *res);
    bo_error job_err;
    bo_error_clear(&job_err);
    double t0 = job__build_now_seconds();
    bo_status st = BO_OK;
    if (scene_path == NULL || out_dir == NULL || res == NULL) {
        st = BO_ERR_NOMEM;
        (void)bo_error_set(&job_err, st, "out of memory");
    } else {
        st = run_pipeline(o, &spec, scene_path, out_dir, res, &job_err);
    }
    if (st == BO_OK) {
        row->triangles = res->triangles;
        row->sah_cost_before = res->sah_cost_before;
        row->sah_cost_after = res->sah_cost_after;
        row->render_seconds = res->render_seconds;
        row->compared = res->compared;
        row->pass = res->pass;
        row->mean_error = res->mean_error;
    } else {
        row->failed = true;
        const char *reason = res && res->fail_reason ? res->fail_reason
                             : st == BO_ERR_IO       ? "io_error"
                             : st == BO_ERR_NOMEM    ? "out_of_memory"
                                                     : "internal";
        (void)snprintf(row->fail_reason, sizeof row->fail_reason, "%s", reason);
        (void)snprintf(row->error, sizeof row->error, "%s",
                       job_err.message[0] ? job_err.message : bo_status_text(st));
    }
    row->total_seconds =
        res && res->total_seconds > 0 ? res->total_seconds : job__build_now_seconds() - t0;
    if (row->total_seconds < 0) {
        row->total_seconds = 0;
    }
    job_pipeline_result_release(res);
    free(res);
    free(out_dir);
    free(scene_path);
}
