# bvhopt_service: the HTTP side of bvhoptd. Links jobs (and through it scenes and
# core); nothing below links it.
add_library(bvhopt_service STATIC
    src/svc_status.c
)
target_include_directories(bvhopt_service PUBLIC include PRIVATE src)
target_link_libraries(bvhopt_service PUBLIC bvhopt_jobs PRIVATE bo_warnings)
