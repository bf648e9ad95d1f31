# bvhopt_service: the HTTP side of bvhoptd. Links jobs (and through it scenes and
# core); nothing below links it. bvhoptd is a thin main() over it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(BO_MHD REQUIRED IMPORTED_TARGET libmicrohttpd)

# The API description is compiled in, so GET /v1/openapi.yaml always matches the build.
set(bo_openapi_c "${CMAKE_CURRENT_BINARY_DIR}/svc_openapi_data.c")
add_custom_command(OUTPUT "${bo_openapi_c}"
    COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/openapi.yaml
            -DOUT=${bo_openapi_c} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
    DEPENDS openapi.yaml embed.cmake
    COMMENT "Embedding service/openapi.yaml")

# The dashboard's pages (/ui/), compiled in the same way (svc_ui.h).
set(bo_ui_files index.html job.html batch.html ui.css ui.js jobs.js job.js batch.js)
set(bo_ui_c "${CMAKE_CURRENT_BINARY_DIR}/svc_ui_data.c")
list(TRANSFORM bo_ui_files PREPEND "ui/" OUTPUT_VARIABLE bo_ui_deps)
string(REPLACE ";" "," bo_ui_names "${bo_ui_files}")
add_custom_command(OUTPUT "${bo_ui_c}"
    COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/ui -DNAMES=${bo_ui_names}
            -DOUT=${bo_ui_c} -P ${CMAKE_CURRENT_SOURCE_DIR}/ui/embed_ui.cmake
    DEPENDS ${bo_ui_deps} ui/embed_ui.cmake
    COMMENT "Embedding service/ui/")

add_library(bvhopt_service STATIC
    src/svc_auth.c
    src/svc_batch_rows.c
    src/svc_batches.c
    src/svc_config.c
    src/svc_dbpool.c
    src/svc_events.c
    src/svc_events_stored.c
    src/svc_files.c
    src/svc_http.c
    src/svc_job_cache.c
    src/svc_job_routes.c
    src/svc_job_view.c
    src/svc_jobs.c
    src/svc_log.c
    src/svc_metrics.c
    src/svc_ops.c
    src/svc_orphans.c
    src/svc_problem.c
    src/svc_query.c
    src/svc_respond.c
    src/svc_route.c
    src/svc_scene_check.c
    src/svc_retention.c
    src/svc_scene_path.c
    src/svc_scenes.c
    src/svc_server.c
    src/svc_sse.c
    src/svc_status.c
    src/svc_ui.c
    src/svc_waiters.c
    src/svc_lease_keeper.c
    src/svc_worker_run.c
    src/svc_workers.c
    "${bo_openapi_c}"
    "${bo_ui_c}"
)
set_target_properties(bvhopt_service PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF)
target_include_directories(bvhopt_service PUBLIC include PRIVATE src)
target_compile_definitions(bvhopt_service PRIVATE _POSIX_C_SOURCE=200809L
    BO_BUNDLED_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes/files")
target_link_libraries(bvhopt_service
    PUBLIC bvhopt_jobs PkgConfig::BO_JANSSON PkgConfig::BO_MHD Threads::Threads
    PRIVATE bo_warnings)

add_executable(bvhoptd tools/bvhoptd_main.c)
set_target_properties(bvhoptd PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
    RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_compile_definitions(bvhoptd PRIVATE _POSIX_C_SOURCE=200809L)
target_link_libraries(bvhoptd PRIVATE bvhopt_service bo_warnings)
