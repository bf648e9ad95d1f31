# bvhopt_jobs: the job layer and the bvhopt command line. Links scenes PUBLIC; jansson
# PRIVATE (only .c files here see it). Jobs may use POSIX (clock_gettime).
find_package(PkgConfig REQUIRED)
pkg_check_modules(BO_JANSSON REQUIRED IMPORTED_TARGET GLOBAL jansson)

# The OpenImageIO shim: the only C++ file, built as a module that img.c loads on the first
# image call (OpenImageIO brings ~260 shared libraries whose start-up cost 0.5 s per
# bvhopt run when linked). It links OpenImageIO only, and is written next to bvhopt.
# pkg-config, not OIIO's CMake config: Debian 12's names /usr/include/opencv4, which exists
# only with libopencv-dev installed.
pkg_check_modules(BO_OIIO REQUIRED IMPORTED_TARGET GLOBAL OpenImageIO)
add_library(bvhopt_imageio MODULE src/img_oiio.cpp)
set_target_properties(bvhopt_imageio PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
    CXX_EXTENSIONS OFF PREFIX "lib" OUTPUT_NAME bvhopt_imageio
    LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_include_directories(bvhopt_imageio PRIVATE src ${CMAKE_SOURCE_DIR}/core/include)
target_link_libraries(bvhopt_imageio PRIVATE PkgConfig::BO_OIIO bo_warnings)

add_library(bvhopt_jobs STATIC
    src/build_run.c
    src/cli.c
    src/cli_build.c
    src/cli_check.c
    src/cli_convert.c
    src/cli_generate.c
    src/cli_json.c
    src/cli_main.c
    src/cli_optimize.c
    src/cli_render.c
    src/cli_inspect.c
    src/compare.c
    src/compare_explain.c
    src/compare_explain_json.c
    src/file_atomic.c
    src/img.c
    src/mesh_weld.c
    src/optimize_run.c
    src/pov_convert.c
    src/pov_gen_contact.c
    src/pov_gen_coplanarcolor.c
    src/pov_gen_deepunion.c
    src/pov_gen_distant.c
    src/pov_gen_mesh.c
    src/pov_gen_nearlight.c
    src/pov_gen_random.c
    src/pov_gen_scaledclose.c
    src/pov_gen_sharedvert.c
    src/pov_gen_smoothnormals.c
    src/pov_generate.c
    src/pov_write.c
    src/render_run.c
    src/ray_judge.c
    src/job_spec.c
    src/job_pipeline.c
    src/job_report.c
    src/povray_ref.c
    src/scene_load.c
    src/trace_file.c
)
set_target_properties(bvhopt_jobs PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF)
target_include_directories(bvhopt_jobs PUBLIC include PRIVATE src)
target_compile_definitions(bvhopt_jobs PRIVATE
    _POSIX_C_SOURCE=200809L
    BO_VERSION="${PROJECT_VERSION}"
    # The scene `bvhopt main` runs on when no --scene is given.
    BO_BUNDLED_SCENE="${CMAKE_SOURCE_DIR}/scenes/files/bunny_npm.obj.gz")
target_link_libraries(bvhopt_jobs
    PUBLIC bvhopt_scenes
    PRIVATE PkgConfig::BO_JANSSON ${CMAKE_DL_LIBS} bo_warnings)
# Built with jobs so that every program and test that can call img_* finds it.
add_dependencies(bvhopt_jobs bvhopt_imageio)
target_compile_definitions(bvhopt_jobs PRIVATE
    BO_IMAGEIO_MODULE_PATH="$<TARGET_FILE:bvhopt_imageio>")

# The bvhopt program: a thin main() over job_cli_run, at the top of the build folder.
add_executable(bvhopt tools/bvhopt_main.c)
set_target_properties(bvhopt PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
    RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_link_libraries(bvhopt PRIVATE bvhopt_jobs bo_warnings)

# The durable job store (SQLite).
include(store.cmake)

# Uploaded scenes (scene_store.h, libarchive) and SHA-256.
include(upload.cmake)
# Nightly batches: `bvhopt batch` and the verdicts against a baseline.
include(batch.cmake)
