/* Mesh import of the team's shared scenes, against the counts and boxes in
 * ../shared/scenes/MANIFEST.md. Skips (exit 77) when the shared folder is absent. */
#include "check.h"
#include "core/mesh.h"
#include "scenes/mesh_import.h"

static const char *shared_dir;

typedef struct expected_scene {
    const char *file;
    uint32_t n_triangles;
    float min[3], max[3]; /* MANIFEST.md, to the digits it prints */
    uint32_t n_degenerate;
} expected_scene;

static void check_scene(const expected_scene *want) {
    char path[4096];
    snprintf(path, sizeof path, "%s/scenes/%s", shared_dir, want->file);
    mesh *m = NULL;
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(scene_mesh_import_file(path, NULL, &m, &err), &err);
    if (!m) {
        return;
    }
    CHECK_EQ(mesh_n_triangles(m), want->n_triangles);
    /* assimp's OBJ reader: one vertex per face corner, none welded or dropped. */
    CHECK_EQ(mesh_n_vertices(m), 3 * (uint64_t)want->n_triangles);
    aabb b = mesh_bounds(m);
    for (int k = 0; k < 3; ++k) {
        /* The manifest prints 6-7 significant digits. */
        CHECK_NEAR(b.min[k], want->min[k], 6e-6);
        CHECK_NEAR(b.max[k], want->max[k], 6e-6);
    }
    CHECK_EQ(mesh_count_degenerate(m), want->n_degenerate);
    mesh_destroy(m);
}

static void test_bunny_npm(void) {
    static const expected_scene bunny = {"bunny_npm.obj.gz",
                                         3674,
                                         {-4.958475f, -0.003149f, -3.729833f},
                                         {4.94885f, 9.654748f, 3.810639f},
                                         0};
    check_scene(&bunny);
}

static void test_crytek_sponza(void) {
    static const expected_scene sponza = {"crytek_sponza.obj.gz",
                                          262205,
                                          {-192.095f, -12.6443f, -118.281f},
                                          {179.991f, 142.943f, 110.543f},
                                          1};
    check_scene(&sponza);
}

int main(int argc, char **argv) {
    shared_dir = bo_test_shared_dir();
    if (!shared_dir) {
        return BO_TEST_SKIP;
    }
    static const bo_test_case cases[] = {
        BO_TEST(test_bunny_npm),
        BO_TEST(test_crytek_sponza),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
