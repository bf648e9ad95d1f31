# Integration tests against a real bvhoptd (owned by the service test work): Python 3
# standard library only, each file its own process, a daemon on 127.0.0.1 port 0 with a
# temporary data folder (tests/service/daemon.py). Run: ctest -L service --output-on-failure
# Guarded so the tree configures before the daemon exists; tests/ is added after service/.
if(NOT TARGET bvhoptd)
    return()
endif()

find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
    set(_bo_python ${Python3_EXECUTABLE})
else()
    set(_bo_python python3)
endif()

# bo_add_service_test(NAME TIMEOUT [EXTRA_LABEL...]): tests/service/test_NAME.py.
function(bo_add_service_test name timeout)
    add_test(NAME test_service_${name}
        COMMAND ${_bo_python} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
            $<TARGET_FILE:bvhoptd> ${CMAKE_SOURCE_DIR})
    set(labels integration service ${ARGN})
    set_tests_properties(test_service_${name} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout})
endfunction()

bo_add_service_test(cycle 120)
bo_add_service_test(cancel 120)
bo_add_service_test(bad_input 180)
bo_add_service_test(concurrency 180)
bo_add_service_test(longpoll 120)
bo_add_service_test(recovery 240)
# No orphaned POV-Ray: kill -9, cancel, drain and wall limit during a reference render.
# Exits 77 (skipped) without povray, unless CI=true (then it fails).
bo_add_service_test(orphans 240 needs_povray)
set_tests_properties(test_service_orphans PROPERTIES SKIP_RETURN_CODE 77)
bo_add_service_test(scene_safety 120)
bo_add_service_test(batches 120 threads)
bo_add_service_test(retention 180 threads)
bo_add_service_test(slow_clients 120 threads)
# The dashboard (/ui/) in headless Chromium: pages, cookie auth, PNG artifacts. Exits 77
# (skipped) without chromium or povray, unless CI=true (then it fails).
bo_add_service_test(ui 120 needs_povray)
set_tests_properties(test_service_ui PROPERTIES SKIP_RETURN_CODE 77)
# The README's curl examples; exits 77 (skipped) until README.md has the section.
bo_add_service_test(readme 180)
set_tests_properties(test_service_readme PROPERTIES SKIP_RETURN_CODE 77)
# Three and two bvhoptd sharing one queue on a throw-away PostgreSQL cluster (kill -9 of
# one, a batch through either, a lease lost to SIGSTOP). Exits 77 (skipped) without the
# PostgreSQL server, unless CI=true (then it fails).
bo_add_service_test(shared_queue 600 postgres)
set_tests_properties(test_service_shared_queue PROPERTIES SKIP_RETURN_CODE 77)
