/* Every bundled scene (the .pov files of scenes/files) parses, passes scene_check and
 * flattens. Under CI's ASan+UBSan build this is the sanitizer run over the bundled
 * scenes. */


#include <dirent.h>

#include "check.h"
#include "core/scene.h"
#include "scenes/scene_parse.h"

static void test_all_bundled_scenes(void) {
    const char *dir = BO_SOURCE_DIR "/scenes/files";
    DIR *d = opendir(dir);
    CHECK(d != NULL);
    if (!d) {
        return;
    }
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        size_t len = strlen(e->d_name);
        if (len < 4 || strcmp(e->d_name + len - 4, ".pov") != 0) {
            continue;
        }
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        scene *s = NULL;
        bo_error err;
        bo_error_clear(&err);
        CHECK_OK(scene_parse_file(path, NULL, &s, NULL, &err), &err);
        if (s) {
            CHECK_OK(scene_check(s, &err), &err);
            mesh *m = NULL;
            CHECK_OK(scene_flatten(s, &m, NULL, &err), &err);
            CHECK(m && mesh_n_triangles(m) > 0);
            mesh_destroy(m);
        }
        scene_destroy(s);
        ++n;
    }
    closedir(d);
    CHECK_GE(n, 3);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_all_bundled_scenes)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
