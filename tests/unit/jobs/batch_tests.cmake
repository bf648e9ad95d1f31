# Batches (owned by the batch work).
# The verdicts, thresholds and writers of jobs/batch_eval.h, white-box on made-up rows: no
# pipeline, no files.
bo_add_test(test_jobs_batch_eval SOURCES test_batch_eval.c LIBS bvhopt_jobs
    PkgConfig::BO_JANSSON LABELS unit TIMEOUT 60)

# `bvhopt batch` as a child process on two bundled scenes: baseline, pass against it, a fail
# against an edited one (JUnit names the scene), a failed scene, usage errors. The povray
# case compares every scene with POV-Ray too (exit 77, skipped, without povray).
bo_add_test(test_jobs_cli_batch SOURCES test_cli_batch.c LIBS bvhopt_core PkgConfig::BO_JANSSON
    LABELS integration TIMEOUT 180)
target_compile_definitions(test_jobs_cli_batch PRIVATE _POSIX_C_SOURCE=200809L
    BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
add_dependencies(test_jobs_cli_batch bvhopt)
add_test(NAME test_jobs_cli_batch_povray COMMAND test_jobs_cli_batch povray)
set_tests_properties(test_jobs_cli_batch_povray PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
    LABELS "integration;needs_povray")
