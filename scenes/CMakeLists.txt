# bvhopt_scenes: scene and mesh input. Links core PUBLIC; assimp and zlib PRIVATE, so only
# this module's .c files see their headers (assimp only in src/mesh_import.c).
# Debian ships both a CMake package and a .pc file for assimp; prefer the former.
find_package(assimp CONFIG QUIET)
if(TARGET assimp::assimp)
    set(_bo_assimp assimp::assimp)
else()
    find_package(PkgConfig REQUIRED)
    pkg_check_modules(BO_ASSIMP REQUIRED IMPORTED_TARGET assimp)
    set(_bo_assimp PkgConfig::BO_ASSIMP)
endif()
find_package(ZLIB REQUIRED)

add_library(bvhopt_scenes STATIC
    src/gz_read.c
    src/mesh_import.c
    src/lexer.c
    src/parser.c
    src/parse_directive.c
    src/parse_include.c
    src/parse_symbols.c
    src/parse_expr.c
    src/parse_texture.c
    src/parse_camera.c
    src/parse_object.c
    src/parse_union.c
    src/parse_mesh.c
    src/parse_mesh2.c
    src/colors_inc.c
    src/scene_warnings.c
)
set_target_properties(bvhopt_scenes PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF)
target_include_directories(bvhopt_scenes PUBLIC include PRIVATE src)
target_link_libraries(bvhopt_scenes
    PUBLIC bvhopt_core
    PRIVATE ${_bo_assimp} ZLIB::ZLIB bo_warnings)
