# Run the built bvhopt program as a child process and check its output, JSON included
# (helpers in cli_run.h). bvhopt_core only for check.h, which includes core/status.h.
foreach(t cli cli_optimize)
    bo_add_test(test_jobs_${t} SOURCES test_${t}.c LIBS bvhopt_core PkgConfig::BO_JANSSON
        LABELS integration TIMEOUT 120)
    # posix_spawn, waitpid and mkdtemp are POSIX.
    target_compile_definitions(test_jobs_${t} PRIVATE _POSIX_C_SOURCE=200809L
        BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
    add_dependencies(test_jobs_${t} bvhopt)
endforeach()
