# Unit tests of the service's pure pieces (white-box: they include service/src headers),
# and a smoke test of the real bvhoptd.
bo_add_test(test_service_status SOURCES test_svc_status.c LIBS bvhopt_service LABELS unit)
foreach(t route query problem auth metrics config job_cache log)
    bo_add_test(test_service_${t} SOURCES test_svc_${t}.c LIBS bvhopt_service LABELS unit)
    target_include_directories(test_service_${t} PRIVATE ${CMAKE_SOURCE_DIR}/service/src)
    target_compile_definitions(test_service_${t} PRIVATE _POSIX_C_SOURCE=200809L)
endforeach()
bo_add_test(test_service_events SOURCES test_svc_events.c LIBS bvhopt_service
    LABELS unit threads)
target_include_directories(test_service_events PRIVATE ${CMAKE_SOURCE_DIR}/service/src)
target_compile_definitions(test_service_events PRIVATE _POSIX_C_SOURCE=200809L)
# Start-up after a crash: temp files of job folders, and POV-Ray survivors named by pid
# files killed, anything else they name left alone (stand-in processes, Linux /proc).
bo_add_test(test_service_orphan_sweep SOURCES test_svc_orphans.c LIBS bvhopt_service
    LABELS integration TIMEOUT 60)
target_include_directories(test_service_orphan_sweep PRIVATE ${CMAKE_SOURCE_DIR}/service/src)
target_compile_definitions(test_service_orphan_sweep PRIVATE _POSIX_C_SOURCE=200809L)

# The real daemon on 127.0.0.1 port 0: upload, job, poll, report, image, SIGTERM -> 0.
find_package(Python3 COMPONENTS Interpreter QUIET)
set(_bo_smoke_python python3)
if(Python3_Interpreter_FOUND)
    set(_bo_smoke_python ${Python3_EXECUTABLE})
endif()
add_test(NAME test_service_smoke
    COMMAND ${_bo_smoke_python} ${CMAKE_CURRENT_SOURCE_DIR}/smoke_bvhoptd.py
        $<TARGET_FILE:bvhoptd> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_service_smoke PROPERTIES TIMEOUT 120 LABELS "integration;threads")
add_test(NAME test_service_smoke_batches
    COMMAND ${_bo_smoke_python} ${CMAKE_CURRENT_SOURCE_DIR}/smoke_batches.py
        $<TARGET_FILE:bvhoptd> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_service_smoke_batches PROPERTIES TIMEOUT 180 LABELS integration)
