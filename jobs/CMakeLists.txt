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
add_library(bvhopt_imageio MODULE images/img_oiio.cpp)
set_target_properties(bvhopt_imageio PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
    CXX_EXTENSIONS OFF PREFIX "lib" OUTPUT_NAME bvhopt_imageio
    LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_include_directories(bvhopt_imageio PRIVATE images ${CMAKE_SOURCE_DIR}/core/include)
target_link_libraries(bvhopt_imageio PRIVATE PkgConfig::BO_OIIO bo_warnings)

add_library(bvhopt_jobs STATIC
    # cli/: the bvhopt command line: one file per command
    cli/cli.c
    cli/cli_build.c
    cli/cli_bvh.c
    cli/cli_check.c
    cli/cli_convert.c
    cli/cli_generate.c
    cli/cli_help.c
    cli/cli_inspect.c
    cli/cli_interrupt.c
    cli/cli_json.c
    cli/cli_main.c
    cli/cli_optimize.c
    cli/cli_progress.c
    cli/cli_render.c
    cli/cli_render_progress.c
    cli/cli_render_report.c
    # pipeline/: one job from spec to report: build, optimize, judge, render
    pipeline/build_run.c
    pipeline/job_pipeline.c
    pipeline/job_report.c
    pipeline/job_spec.c
    pipeline/optimize_run.c
    pipeline/ray_judge.c
    pipeline/render_run.c
    pipeline/scene_load.c
    pipeline/trace_file.c
    # images/: images: OpenImageIO through a loaded module, comparisons
    images/compare.c
    images/compare_explain.c
    images/compare_explain_json.c
    images/compare_png.c
    images/img.c
    # povray/: POV-Ray: reference renders, mesh conversion and .pov writing
    povray/mesh_weld.c
    povray/pov_convert.c
    povray/pov_write.c
    povray/povray_ref.c
    # generate/: generated adversarial test scenes
    generate/pov_gen_contact.c
    generate/pov_gen_coplanarcolor.c
    generate/pov_gen_deepunion.c
    generate/pov_gen_distant.c
    generate/pov_gen_mesh.c
    generate/pov_gen_nearlight.c
    generate/pov_gen_random.c
    generate/pov_gen_scaledclose.c
    generate/pov_gen_sharedvert.c
    generate/pov_gen_smoothnormals.c
    generate/pov_generate.c
    # files/: atomic file writes, tree files
    files/bvh_io.c
    files/file_atomic.c
)
set_target_properties(bvhopt_jobs PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF)
# Each folder holds one part; their private headers are found by name across parts.
set(BO_JOBS_PRIVATE_DIRS
    ${CMAKE_CURRENT_SOURCE_DIR}/batch ${CMAKE_CURRENT_SOURCE_DIR}/cli
    ${CMAKE_CURRENT_SOURCE_DIR}/files ${CMAKE_CURRENT_SOURCE_DIR}/generate
    ${CMAKE_CURRENT_SOURCE_DIR}/images ${CMAKE_CURRENT_SOURCE_DIR}/pipeline
    ${CMAKE_CURRENT_SOURCE_DIR}/povray ${CMAKE_CURRENT_SOURCE_DIR}/store
    ${CMAKE_CURRENT_SOURCE_DIR}/store/sqlite ${CMAKE_CURRENT_SOURCE_DIR}/upload
    CACHE INTERNAL "private header folders of bvhopt_jobs (unit tests of its parts)")
target_include_directories(bvhopt_jobs PUBLIC include PRIVATE ${BO_JOBS_PRIVATE_DIRS})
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
include(store/store.cmake)

# Uploaded scenes (scene_store.h, libarchive) and SHA-256.
include(upload/upload.cmake)
# Nightly batches: `bvhopt batch` and the verdicts against a baseline.
include(batch/batch.cmake)
