/* Removing a test's temporary folders: the one walker the C tests share, so each test
 * cleans up what it made (any depth) the same way. */
#ifndef BO_TEST_TEMP_TREE_H
#define BO_TEST_TEMP_TREE_H

#include <dirent.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Removes path: a file, a symlink (not what it points at) or a folder with everything
 * in it. True when path is gone afterwards (or was never there). */
static inline bool bo_test_remove_tree(const char *path) {
    struct stat st;
    if (lstat(path, &st) != 0) {
        return true;
    }
    bool ok = true;
    if (S_ISDIR(st.st_mode)) {
        DIR *d = opendir(path);
        const struct dirent *e;
        while (d != NULL && (e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) {
                continue;
            }
            char child[4096];
            if (snprintf(child, sizeof child, "%s/%s", path, e->d_name) >= (int)sizeof child) {
                ok = false;
                continue;
            }
            ok = bo_test_remove_tree(child) && ok;
        }
        if (d != NULL) {
            (void)closedir(d);
        }
        return rmdir(path) == 0 && ok;
    }
    return unlink(path) == 0 && ok;
}

#endif
