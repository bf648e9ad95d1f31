/* img_*: loads the OpenImageIO module on the first call (see img_module.h for why) and
 * forwards to it. The module is looked for, in order: $BVHOPT_IMAGEIO_MODULE; next to
 * the running program; in ../lib/bvhopt/ from it (an installed layout); at the path the
 * build put it (tests run from their own folders). img_preload_async runs the same
 * pthread_once load on a thread of its own. */
#define _GNU_SOURCE /* SCHED_IDLE */
#include "img_module.h"
#include "jobs/img.h"

#include <dlfcn.h>
#include <limits.h>
#include <stdbool.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct img_module {
    void *handle;
    img_module_write_fn write_exr;
    img_module_write_fn write_png;
    img_module_read_fn read;
    img_module_free_fn free_pixels;
    const char *(*version)(void);
    char error[BO_ERROR_MESSAGE_MAX]; /* why loading failed */
} img_module;

/* Loaded once per process and never unloaded: the one process-wide state in jobs, as
 * the dynamic loader's own state is process-wide anyway. */
static img_module module;
static pthread_once_t module_once = PTHREAD_ONCE_INIT;

static void *try_open(const char *path, char *tried, size_t tried_size) {
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        size_t n = strlen(tried);
        const char *why = dlerror();
        /* The list of tries is a message: cut short when it is full, on purpose. */
        if (snprintf(tried + n, tried_size - n, "%s%s (%s)", n ? "; " : "", path,
                     why ? why : "not loadable") < 0) {
            tried[n] = '\0';
        }
    }
    return h;
}

/* Room for the paths tried and why, leaving space in module.error for the text around
 * them. */
#define TRIED_MAX (BO_ERROR_MESSAGE_MAX - 96)

static void load_module(void) {
    char tried[TRIED_MAX] = "";
    void *h = NULL;
    const char *env = getenv("BVHOPT_IMAGEIO_MODULE");
    if (env && *env) {
        h = try_open(env, tried, sizeof tried);
    }
    char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (!h && n > 0) {
        exe[n] = '\0';
        char *slash = strrchr(exe, '/');
        if (slash) {
            *slash = '\0';
            char path[PATH_MAX + 64];
            snprintf(path, sizeof path, "%s/%s", exe, IMG_MODULE_FILE);
            if (access(path, F_OK) == 0) {
                h = try_open(path, tried, sizeof tried);
            }
            if (!h) {
                snprintf(path, sizeof path, "%s/../lib/bvhopt/%s", exe, IMG_MODULE_FILE);
                if (access(path, F_OK) == 0) {
                    h = try_open(path, tried, sizeof tried);
                }
            }
        }
    }
#ifdef BO_IMAGEIO_MODULE_PATH
    if (!h) {
        h = try_open(BO_IMAGEIO_MODULE_PATH, tried, sizeof tried);
    }
#endif
    if (!h) {
        snprintf(module.error, sizeof module.error, "cannot load the image module %s: %s",
                 IMG_MODULE_FILE, *tried ? tried : "not found next to the program");
        return;
    }
    /* dlsym returns void *; converting it to a function pointer is what POSIX
     * requires to work. */
    *(void **)(&module.write_exr) = dlsym(h, "img_module_write_exr");
    *(void **)(&module.write_png) = dlsym(h, "img_module_write_png");
    *(void **)(&module.read) = dlsym(h, "img_module_read");
    *(void **)(&module.free_pixels) = dlsym(h, "img_module_free");
    *(void **)(&module.version) = dlsym(h, "img_module_version");
    if (!module.write_exr || !module.write_png || !module.read || !module.free_pixels) {
        snprintf(module.error, sizeof module.error,
                 "the image module %s lacks its functions", IMG_MODULE_FILE);
        dlclose(h);
        module.write_exr = module.write_png = NULL;
        module.read = NULL;
        module.free_pixels = NULL;
        return;
    }
    module.handle = h;
}

static bo_status ensure_module(const char *path, bo_error *err) {
    if (pthread_once(&module_once, load_module) != 0 || !module.handle) {
        return bo_error_set(err, BO_ERR_EXTERNAL, "%s: %s", path,
                            module.error[0] ? module.error : "image module not loaded");
    }
    return BO_OK;
}

bo_status img_write_exr(const char *path, const float *rgb, uint32_t width, uint32_t height,
                        bo_error *err) {
    bo_status st = ensure_module(path, err);
    return st != BO_OK ? st : module.write_exr(path, rgb, width, height, err);
}

bo_status img_write_png(const char *path, const float *rgb, uint32_t width, uint32_t height,
                        bo_error *err) {
    bo_status st = ensure_module(path, err);
    return st != BO_OK ? st : module.write_png(path, rgb, width, height, err);
}

typedef struct png_job {
    const char *path;
    const float *rgb;
    uint32_t width, height;
    bo_error err;
    bo_status st;
} png_job;

static void *png_main(void *arg) {
    png_job *j = arg;
    j->st = module.write_png(j->path, j->rgb, j->width, j->height, &j->err);
    return NULL;
}

bo_status img_write_exr_png(const char *exr_path, const char *png_path, const float *rgb,
                            uint32_t width, uint32_t height, bo_error *err) {
    bo_status st = ensure_module(exr_path, err);
    if (st != BO_OK) {
        return st;
    }
    png_job j = {.path = png_path, .rgb = rgb, .width = width, .height = height, .st = BO_OK};
    bo_error_clear(&j.err);
    pthread_t thread;
    bool threaded = pthread_create(&thread, NULL, png_main, &j) == 0;
    st = module.write_exr(exr_path, rgb, width, height, err);
    if (threaded) {
        (void)pthread_join(thread, NULL);
    } else {
        png_main(&j);
    }
    if (st == BO_OK && j.st != BO_OK) {
        st = j.st;
        if (err != NULL && err->status == BO_OK) {
            *err = j.err;
        }
    }
    return st;
}

bo_status img_read(const char *path, float **pixels, uint32_t *width, uint32_t *height,
                   uint32_t *channels, bo_error *err) {
    *pixels = NULL;
    bo_status st = ensure_module(path, err);
    return st != BO_OK ? st : module.read(path, pixels, width, height, channels, err);
}

void img_free(float *pixels) {
    /* A buffer can only come from a loaded module. */
    if (pixels && module.free_pixels) {
        module.free_pixels(pixels);
    }
}

struct img_preload {
    pthread_t thread;
    atomic_bool done;
};

static void *preload_main(void *arg) {
    img_preload *p = arg;
#if defined(SCHED_IDLE)
    /* The load (~0.5 s of relocations) runs only on a core nothing else wants: beside the
     * one-thread phases, and not inside the timings of the phases that use every core
     * (it shared the cores with the render before). A caller that needs the module
     * waits for it, which leaves a core idle for it. */
    struct sched_param idle = {0};
    (void)pthread_setschedparam(pthread_self(), SCHED_IDLE, &idle);
#endif
    (void)pthread_once(&module_once, load_module);
    atomic_store(&p->done, true);
    return NULL;
}

bool img_preload_done(img_preload *p) {
    return p == NULL || atomic_load(&p->done);
}

bo_status img_preload_async(img_preload **out, bo_error *err) {
    *out = NULL;
    img_preload *p = malloc(sizeof *p);
    if (p == NULL) {
        return bo_error_set(err, BO_ERR_NOMEM, "out of memory to preload the image module");
    }
    atomic_init(&p->done, false);
    int rc = pthread_create(&p->thread, NULL, preload_main, p);
    if (rc != 0) {
        free(p);
        return bo_error_set(err, BO_ERR_EXTERNAL,
                            "cannot start a thread to preload the image module: %s", strerror(rc));
    }
    *out = p;
    return BO_OK;
}

void img_preload_join(img_preload *p) {
    if (p != NULL) {
        (void)pthread_join(p->thread, NULL);
        free(p);
    }
}

const char *img_library_version(void) {
    if (pthread_once(&module_once, load_module) != 0 || !module.handle || !module.version) {
        return "OpenImageIO (module not loaded)";
    }
    return module.version();
}
