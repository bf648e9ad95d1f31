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

# `bvhopt batch --slurm`: the rows read back from the tasks' row files, every way a task can
# leave none (white-box, no Slurm), and the task's refusals.
bo_add_test(test_jobs_batch_slurm_gather SOURCES test_batch_slurm_gather.c LIBS bvhopt_jobs
    LABELS unit TIMEOUT 60)
target_include_directories(test_jobs_batch_slurm_gather PRIVATE ${BO_JOBS_PRIVATE_DIRS})
target_compile_definitions(test_jobs_batch_slurm_gather PRIVATE _POSIX_C_SOURCE=200809L)
# ... and end to end on a throw-away single-node Slurm (tests/harness/slurm_cluster.sh):
# the same report as in-process, a failed scene and a lost row. Not excluded by default: CI
# installs Slurm (.ci/packages.txt); without it the test exits 77 (skipped), unless CI=true.
find_package(Python3 COMPONENTS Interpreter QUIET)
set(_bo_batch_python python3)
if(Python3_Interpreter_FOUND)
    set(_bo_batch_python ${Python3_EXECUTABLE})
endif()
add_test(NAME test_jobs_cli_batch_slurm COMMAND ${_bo_batch_python}
    ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_batch_slurm.py --bvhopt $<TARGET_FILE:bvhopt>
    --cluster ${CMAKE_SOURCE_DIR}/tests/harness/slurm_cluster.sh
    --scenes ${CMAKE_SOURCE_DIR}/scenes/files)
set_tests_properties(test_jobs_cli_batch_slurm PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77
    LABELS "integration;slurm")
