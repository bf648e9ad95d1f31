# Fuzzing (clang-14 with libFuzzer; targets bvh, bvh_file, scene_parse, request, scene_tar):
#   cmake --preset fuzz && cmake --build --preset fuzz
#   mkdir -p /tmp/fz && build/fuzz/tests/fuzz/fuzz_request /tmp/fz tests/fuzz/corpus/request \
#       -dict=tests/fuzz/request.dict -max_total_time=300 -jobs=1 -artifact_prefix=/tmp/fz-
# The first folder receives the new inputs (keep it out of the tree; the committed seeds
# come from make_*_corpus.py). A crasher goes, with a name that says what it breaks, into
# regress/NAME/ and the fix into the same commit; CTest replays corpus/ and regress/:
#   ctest --test-dir build/dev -L fuzz_regress        (or: fuzz_replay_NAME FILE...)
#
# bo_add_fuzz_target(NAME SOURCES src... LIBS lib... [INCLUDES dir...] [DEFINES def...])
# Always: a replay executable (plain C, any compiler) registered as test
# fuzz_replay_NAME, running corpus/NAME and regress/NAME. With BO_FUZZ=ON (clang):
# also the libFuzzer binary fuzz_NAME.
# INCLUDES and DEFINES are for white-box targets (service/src headers, POSIX).
#
# BO_FUZZ alone adds no sanitizer. Configure with BO_SANITIZE=address,undefined (the
# `fuzz` preset does) to instrument the libraries too; without it, the fuzz binaries
# themselves still get ASan and UBSan, so that a fuzzer never runs bare.
if(BO_FUZZ AND NOT BO_SANITIZE)
    message(STATUS "BO_FUZZ without BO_SANITIZE: only the fuzz binaries get ASan+UBSan")
    set(_bo_fuzz_san -fsanitize=address,undefined -fno-sanitize-recover=all
        -fno-omit-frame-pointer)
endif()
function(bo_add_fuzz_target name)
    cmake_parse_arguments(F "" "" "SOURCES;LIBS;INCLUDES;DEFINES" ${ARGN})
    set(targets fuzz_replay_${name})
    add_executable(fuzz_replay_${name} replay_main.c ${F_SOURCES})
    add_test(NAME fuzz_replay_${name}
        COMMAND fuzz_replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                ${CMAKE_CURRENT_SOURCE_DIR}/regress/${name})
    set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 300 LABELS fuzz_regress)
    if(BO_FUZZ)
        add_executable(fuzz_${name} ${F_SOURCES})
        target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${_bo_fuzz_san})
        target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${_bo_fuzz_san})
        list(APPEND targets fuzz_${name})
    endif()
    foreach(t IN LISTS targets)
        target_link_libraries(${t} PRIVATE bo_warnings ${F_LIBS})
        target_include_directories(${t} PRIVATE ${F_INCLUDES})
        target_compile_definitions(${t} PRIVATE ${F_DEFINES})
    endforeach()
endfunction()

bo_add_fuzz_target(bvh SOURCES fuzz_bvh.c LIBS bvhopt_core)
# The tree-file decoder against a fixed mesh; its seeds come from make_bvh_file_corpus
# (a C writer: the files need core's builders and the mesh's hash):
#   build/dev/tests/fuzz/make_bvh_file_corpus tests/fuzz/corpus/bvh_file
bo_add_fuzz_target(bvh_file SOURCES fuzz_bvh_file.c LIBS bvhopt_core)
add_executable(make_bvh_file_corpus make_bvh_file_corpus.c)
target_link_libraries(make_bvh_file_corpus PRIVATE bo_warnings bvhopt_core)
bo_add_fuzz_target(scene_parse SOURCES fuzz_scene_parse.c LIBS bvhopt_scenes)
# Router, query parameters and JSON job specs (white-box: svc_route.h and svc_query.h
# are private to the service, as for tests/unit/service).
bo_add_fuzz_target(request SOURCES fuzz_request.c
    LIBS bvhopt_service PkgConfig::BO_JANSSON
    INCLUDES ${CMAKE_SOURCE_DIR}/service/src
    DEFINES _POSIX_C_SOURCE=200809L)
# Tar uploads into a scene store (nftw and realpath: XSI).
bo_add_fuzz_target(scene_tar SOURCES fuzz_scene_tar.c LIBS bvhopt_jobs DEFINES _XOPEN_SOURCE=700)
