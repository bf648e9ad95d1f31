# The durable job store (job_store.h): SQLite, linked PRIVATE into bvhopt_jobs.
find_package(SQLite3 REQUIRED)
target_sources(bvhopt_jobs PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_queue.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_query.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_schema.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_batch.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_retention.c)
target_link_libraries(bvhopt_jobs PRIVATE SQLite::SQLite3)
