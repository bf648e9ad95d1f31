# Uploaded scenes and SHA-256 (owned by the upload work).
# libarchive extracts uploaded tars; only scene_store_tar.c includes it.
pkg_check_modules(BO_ARCHIVE REQUIRED IMPORTED_TARGET GLOBAL libarchive)
target_sources(bvhopt_jobs PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/sha256.c
    ${CMAKE_CURRENT_LIST_DIR}/scene_store.c
    ${CMAKE_CURRENT_LIST_DIR}/scene_store_tar.c
    ${CMAKE_CURRENT_LIST_DIR}/scene_store_tree.c)
# realpath(3) is in POSIX's XSI option: glibc declares it for _XOPEN_SOURCE (700 includes
# _POSIX_C_SOURCE 200809L), not for _POSIX_C_SOURCE alone. Only this file needs it.
set_source_files_properties(${CMAKE_CURRENT_LIST_DIR}/scene_store.c PROPERTIES
    COMPILE_DEFINITIONS _XOPEN_SOURCE=700)
target_link_libraries(bvhopt_jobs PRIVATE PkgConfig::BO_ARCHIVE)
