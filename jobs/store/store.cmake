# The durable job store (job_store.h): the interface in job_store.c, SQLite (sqlite/) and
# PostgreSQL (postgresql/, libpq) back ends, all linked PRIVATE into bvhopt_jobs.
find_package(SQLite3 REQUIRED)
target_sources(bvhopt_jobs PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/job_store.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_sqlite.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_queue.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_query.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_schema.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_batch.c
    ${CMAKE_CURRENT_LIST_DIR}/sqlite/job_store_retention.c)
target_link_libraries(bvhopt_jobs PRIVATE SQLite::SQLite3)

# libpq (libpq-dev, in .ci/packages.txt). Without it the build still works and a
# postgresql:// location is refused with a message saying so.
pkg_check_modules(BO_LIBPQ IMPORTED_TARGET GLOBAL libpq)
if(BO_LIBPQ_FOUND)
    file(GLOB BO_PG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/postgresql/*.c)
    list(FILTER BO_PG_SOURCES EXCLUDE REGEX "pg_unavailable\\.c$")
    target_sources(bvhopt_jobs PRIVATE ${BO_PG_SOURCES})
    target_include_directories(bvhopt_jobs PRIVATE ${CMAKE_CURRENT_LIST_DIR}/postgresql)
    target_link_libraries(bvhopt_jobs PRIVATE PkgConfig::BO_LIBPQ)
else()
    message(WARNING "libpq not found: bvhopt will refuse postgresql:// job stores")
    target_sources(bvhopt_jobs PRIVATE ${CMAKE_CURRENT_LIST_DIR}/postgresql/pg_unavailable.c)
endif()
