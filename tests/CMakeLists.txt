add_library(bo_test_harness INTERFACE)
target_include_directories(bo_test_harness INTERFACE harness)
target_link_libraries(bo_test_harness INTERFACE bo_warnings bvhopt_core)
target_compile_definitions(bo_test_harness INTERFACE
    BO_SHARED_DIR="${BO_SHARED_DIR}" BO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_subdirectory(unit/core)
add_subdirectory(unit/scenes)
add_subdirectory(unit/jobs)
add_subdirectory(unit/service)
add_subdirectory(arch)
add_subdirectory(golden)
add_subdirectory(perf)
add_subdirectory(fuzz)
