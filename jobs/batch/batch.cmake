# Nightly batches (owned by the batch work): `bvhopt batch` (cli_batch.c) and the verdicts
# against a baseline with their JSON, Markdown and JUnit forms (jobs/batch_eval.h; pure
# logic, jansson only).
target_sources(bvhopt_jobs PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/batch_eval.c
    ${CMAKE_CURRENT_LIST_DIR}/batch_json.c
    ${CMAKE_CURRENT_LIST_DIR}/batch_report.c
    ${CMAKE_CURRENT_LIST_DIR}/../cli/cli_batch.c)
