find_package(ZLIB REQUIRED)

# Writes its OBJ/PLY/glTF/.gz inputs to a mkdtemp folder; zlib makes the .gz files.
bo_add_test(test_scenes_mesh_import SOURCES test_mesh_import.c
    LIBS bvhopt_scenes ZLIB::ZLIB LABELS unit TIMEOUT 60)

# ../shared/scenes: bunny (3674 triangles) and Crytek Sponza (262205); skips without it.
bo_add_test(test_scenes_mesh_import_shared SOURCES test_mesh_import_shared.c
    LIBS bvhopt_scenes LABELS unit needs_shared TIMEOUT 120)
# mkdtemp is POSIX; the library itself stays ISO C.
target_compile_definitions(test_scenes_mesh_import PRIVATE _POSIX_C_SOURCE=200809L)
