# Run the built bvhopt program as a child process and check its output, JSON included
# (helpers in cli_run.h). bvhopt_core only for check.h, which includes core/status.h;
# the scene tests also read what bvhopt wrote with the parser (bvhopt_scenes).
foreach(t cli cli_optimize cli_check cli_convert cli_generate)
    bo_add_test(test_jobs_${t} SOURCES test_${t}.c LIBS bvhopt_scenes PkgConfig::BO_JANSSON
        LABELS integration TIMEOUT 120)
    # posix_spawn, waitpid and mkdtemp are POSIX.
    target_compile_definitions(test_jobs_${t} PRIVATE _POSIX_C_SOURCE=200809L
        BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
    add_dependencies(test_jobs_${t} bvhopt)
endforeach()

# POV-Ray renders a converted scene; exits 77 (skipped) when povray is not on PATH.
bo_add_test(test_jobs_cli_convert_povray SOURCES test_cli_convert_povray.c
    LIBS bvhopt_core PkgConfig::BO_JANSSON LABELS integration needs_povray TIMEOUT 120)
target_compile_definitions(test_jobs_cli_convert_povray PRIVATE _POSIX_C_SOURCE=200809L
    BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
add_dependencies(test_jobs_cli_convert_povray bvhopt)
