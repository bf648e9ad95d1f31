# bo_add_fuzz_target(NAME SOURCES src... LIBS lib...)
# Always: a replay executable (plain C, any compiler) registered as test
# fuzz_replay_NAME, running corpus/NAME and regress/NAME. With BO_FUZZ=ON (clang):
# also the libFuzzer binary fuzz_NAME, e.g.
#   build/fuzz/tests/fuzz/fuzz_bvh tests/fuzz/corpus/bvh -max_total_time=60
function(bo_add_fuzz_target name)
    cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(fuzz_replay_${name} replay_main.c ${F_SOURCES})
    target_link_libraries(fuzz_replay_${name} PRIVATE bo_warnings ${F_LIBS})
    add_test(NAME fuzz_replay_${name}
        COMMAND fuzz_replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                ${CMAKE_CURRENT_SOURCE_DIR}/regress/${name})
    set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 300 LABELS fuzz_regress)
    if(BO_FUZZ)
        add_executable(fuzz_${name} ${F_SOURCES})
        target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
        target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
        target_link_libraries(fuzz_${name} PRIVATE bo_warnings ${F_LIBS})
    endif()
endfunction()

bo_add_fuzz_target(bvh SOURCES fuzz_bvh.c LIBS bvhopt_core)
bo_add_fuzz_target(scene_parse SOURCES fuzz_scene_parse.c LIBS bvhopt_scenes)
