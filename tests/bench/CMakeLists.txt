# The bench scripts' own logic (not their measurements): fast, no scenes needed.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
    set(_bo_bench_python ${Python3_EXECUTABLE})
else()
    set(_bo_bench_python python3)
endif()

add_test(NAME test_bench_plots
    COMMAND ${_bo_bench_python} ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_plots.py)
set_tests_properties(test_bench_plots PROPERTIES TIMEOUT 60 LABELS unit SKIP_RETURN_CODE 77)
