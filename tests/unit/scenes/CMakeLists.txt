find_package(ZLIB REQUIRED)

# Writes its OBJ/PLY/glTF/.gz inputs to a mkdtemp folder; zlib makes the .gz files.
bo_add_test(test_scenes_mesh_import SOURCES test_mesh_import.c
    LIBS bvhopt_scenes ZLIB::ZLIB LABELS unit TIMEOUT 60)

# ../shared/scenes: bunny (3674 triangles) and Crytek Sponza (262205); skips without it.
bo_add_test(test_scenes_mesh_import_shared SOURCES test_mesh_import_shared.c
    LIBS bvhopt_scenes LABELS unit needs_shared TIMEOUT 120)
# mkdtemp is POSIX; the library itself stays ISO C.
target_compile_definitions(test_scenes_mesh_import PRIVATE _POSIX_C_SOURCE=200809L)

# The scene parser. test_lexer is white-box (scenes/src/lexer.h).
bo_add_test(test_scenes_lexer SOURCES test_lexer.c LIBS bvhopt_scenes LABELS unit TIMEOUT 60)
target_include_directories(test_scenes_lexer PRIVATE ${CMAKE_SOURCE_DIR}/scenes/src)
foreach(t parse_expr parse_mesh parse_include parse_bundled)
    bo_add_test(test_scenes_${t} SOURCES test_${t}.c LIBS bvhopt_scenes LABELS unit TIMEOUT 60)
endforeach()
# Objects: degenerate triangles, deep nesting (parsed on a 256 KiB pthread stack),
# camera and end-of-file positions.
bo_add_test(test_scenes_parse_objects SOURCES test_parse_objects.c LIBS bvhopt_scenes
    Threads::Threads LABELS unit TIMEOUT 120)
# mkdtemp and symlink are POSIX.
target_compile_definitions(test_scenes_parse_include PRIVATE _POSIX_C_SOURCE=200809L)
target_compile_definitions(test_scenes_parse_objects PRIVATE _POSIX_C_SOURCE=200809L)
target_compile_definitions(test_scenes_parse_bundled PRIVATE _POSIX_C_SOURCE=200809L)

# The renderer (core/render.h) on the three POV-Ray test scenes: thread count and tree
# never change the image.
bo_add_test(test_scenes_render SOURCES test_render.c LIBS bvhopt_scenes LABELS unit threads
    TIMEOUT 120)
# Re-traced pixels and the pixel inspector: the full render's values, records that add up.
bo_add_test(test_scenes_render_inspect SOURCES test_render_inspect.c LIBS bvhopt_scenes
    LABELS unit threads TIMEOUT 120)
# Geometry far from the origin: no acne, and unseen geometry changes no pixel.
bo_add_test(test_scenes_render_far SOURCES test_render_far.c LIBS bvhopt_scenes
    LABELS unit threads TIMEOUT 120)
