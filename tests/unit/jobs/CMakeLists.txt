# Runs the built bvhopt program as a child process and checks its output, JSON included.
# (bvhopt_core only for check.h, which includes core/status.h.)
bo_add_test(test_jobs_cli SOURCES test_cli.c LIBS bvhopt_core PkgConfig::BO_JANSSON
    LABELS integration TIMEOUT 120)
# posix_spawn, waitpid and mkdtemp are POSIX.
target_compile_definitions(test_jobs_cli PRIVATE _POSIX_C_SOURCE=200809L
    BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
add_dependencies(test_jobs_cli bvhopt)
