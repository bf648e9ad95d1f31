/* Plain-C replay driver for the fuzz targets: runs LLVMFuzzerTestOneInput on every file
 * of the folders given on the command line (seed corpus and kept crashers), or on files
 * named directly, so that every build, gcc included, replays them under CTest.
 *
 * A folder is read in name order (a failure replays the same way everywhere); its
 * dot-files, README* files and subfolders are not inputs. A missing folder is skipped
 * (an empty regress folder may not exist in a checkout), but no input at all fails.
 * Each input's name is printed before it runs: a target reports a broken invariant by
 * aborting, and the last name printed is the input that did it. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <dirent.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int run_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return 1;
    }
    size_t cap = 1 << 16, n = 0;
    uint8_t *buf = malloc(cap);
    size_t got;
    while (buf && (got = fread(buf + n, 1, cap - n, f)) > 0) {
        n += got;
        if (n == cap) {
            uint8_t *nb = realloc(buf, cap * 2);
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    int read_error = ferror(f);
    (void)fclose(f); /* read-only */
    if (!buf || read_error) {
        free(buf);
        fprintf(stderr, "replay: cannot read %s\n", path);
        return 1;
    }
    fprintf(stderr, "replay: %s (%zu bytes)\n", path, n);
    LLVMFuzzerTestOneInput(buf, n);
    free(buf);
    return 0;
}

static int cmp_name(const void *a, const void *b) {
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static bool is_input_name(const char *name) {
    return name[0] != '.' && strncmp(name, "README", 6) != 0;
}

/* Replays the regular files of dir in name order; adds to *n_files. */
static int run_dir(const char *dir, DIR *d, int *n_files) {
    char **names = NULL;
    size_t n = 0, cap = 0;
    int failures = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!is_input_name(e->d_name)) {
            continue;
        }
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            char **nv = realloc(names, cap * sizeof *nv);
            if (!nv) {
                fprintf(stderr, "replay: out of memory listing %s\n", dir);
                failures = 1;
                break;
            }
            names = nv;
        }
        size_t len = strlen(dir) + strlen(e->d_name) + 2;
        if ((names[n] = malloc(len)) == NULL) {
            fprintf(stderr, "replay: out of memory listing %s\n", dir);
            failures = 1;
            break;
        }
        (void)snprintf(names[n], len, "%s/%s", dir, e->d_name); /* sized to fit */
        n++;
    }
    if (n > 1) {
        qsort(names, n, sizeof *names, cmp_name);
    }
    for (size_t i = 0; i < n; i++) {
        struct stat sb;
        if (stat(names[i], &sb) == 0 && S_ISREG(sb.st_mode)) {
            failures += run_file(names[i]);
            ++*n_files;
        }
        free(names[i]);
    }
    free(names);
    return failures;
}

int main(int argc, char **argv) {
    int n_files = 0, failures = 0;
    for (int a = 1; a < argc; ++a) {
        struct stat sb;
        if (stat(argv[a], &sb) != 0) {
            fprintf(stderr, "replay: %s does not exist, skipped\n", argv[a]);
            continue;
        }
        if (S_ISREG(sb.st_mode)) {
            failures += run_file(argv[a]);
            ++n_files;
            continue;
        }
        DIR *d = opendir(argv[a]);
        if (!d) {
            fprintf(stderr, "replay: cannot open the folder %s\n", argv[a]);
            failures++;
            continue;
        }
        failures += run_dir(argv[a], d, &n_files);
        (void)closedir(d); /* read-only */
    }
    fprintf(stderr, "replayed %d inputs\n", n_files);
    if (n_files == 0) {
        fprintf(stderr, "replay: no inputs found\n");
        return 1;
    }
    return failures ? 1 : 0;
}
