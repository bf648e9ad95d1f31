# Benchmarks are scripts driving the bvhopt CLI; see bench/README.md.

# raycast_bench (driven by bench/raycaster.py): bvhopt's raycaster against Embree 3 on the
# same rays. Built only when Embree 3 is installed (Debian 12: libembree-dev); Embree is
# used nowhere else.
find_package(embree 3 QUIET)
if(TARGET embree)
    set(_bo_embree embree)
else()
    find_package(PkgConfig QUIET)
    if(PkgConfig_FOUND)
        pkg_check_modules(BO_EMBREE QUIET IMPORTED_TARGET embree3)
    endif()
    if(TARGET PkgConfig::BO_EMBREE)
        set(_bo_embree PkgConfig::BO_EMBREE)
    endif()
endif()
if(_bo_embree)
    add_executable(raycast_bench raycast/raycast_bench.c raycast/bench_rays.c
        raycast/bench_embree.c raycast/bench_judge.c raycast/raycast_bench_json.c)
    target_link_libraries(raycast_bench PRIVATE bvhopt_scenes bvhopt_core ${_bo_embree}
        Threads::Threads bo_warnings)
    # A second's smoke test of raycast_bench and of bench/raycaster.py's tables on the
    # bundled bunny (every node width, both Embree build qualities and packet groupings).
    find_package(Python3 COMPONENTS Interpreter QUIET)
    if(Python3_Interpreter_FOUND)
        add_test(NAME bench_raycast_smoke
            COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/raycast/smoke_test.py
                $<TARGET_FILE:raycast_bench> ${PROJECT_SOURCE_DIR})
        set_tests_properties(bench_raycast_smoke PROPERTIES TIMEOUT 120 LABELS "bench")
    endif()
else()
    message(STATUS "Embree 3 not found: bench/raycast (raycast_bench) is not built")
endif()

# The 200-scene fidelity run against POV-Ray (bvhopt generate random, seeds 1-200, both
# intersection modes): label slow, so the default suite (ctest -LE slow) skips it. The
# summary goes to the build folder; bench/results/fidelity.md is a recorded run.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
    add_test(NAME bench_fidelity_random
        COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/fidelity_random.py
            --build ${CMAKE_BINARY_DIR} --seeds 1-200
            --out ${CMAKE_BINARY_DIR}/fidelity_random.md)
    set_tests_properties(bench_fidelity_random PROPERTIES TIMEOUT 7200
        LABELS "slow;needs_povray")
endif()

# store_bench (driven by bench/service.py --backends): claim + finish throughput of the job
# store on each back end (SQLite, PostgreSQL), without HTTP or the pipeline.
add_executable(store_bench store/store_bench.c)
target_link_libraries(store_bench PRIVATE bvhopt_jobs Threads::Threads bo_warnings)
