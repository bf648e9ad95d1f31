# Nightly batches (owned by the batch work): `bvhopt batch` (cli_batch.c; one scene's run in
# cli_batch_scene.c; the --slurm executor in cli_batch_slurm.c) and the verdicts
# against a baseline with their JSON, Markdown and JUnit forms (jobs/batch_eval.h; pure
# logic, jansson only).
target_sources(bvhopt_jobs PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/batch_eval.c
    ${CMAKE_CURRENT_LIST_DIR}/batch_json.c
    ${CMAKE_CURRENT_LIST_DIR}/batch_report.c
    ${CMAKE_CURRENT_LIST_DIR}/../cli/cli_batch.c
    ${CMAKE_CURRENT_LIST_DIR}/../cli/cli_batch_scene.c
    ${CMAKE_CURRENT_LIST_DIR}/../cli/cli_batch_slurm.c)
# realpath(3) is in POSIX's XSI option: glibc declares it for _XOPEN_SOURCE (700 includes
# _POSIX_C_SOURCE 200809L). The Slurm executor needs it for sbatch's absolute --output.
set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/../cli/cli_batch_slurm.c PROPERTIES
    COMPILE_DEFINITIONS _XOPEN_SOURCE=700)
