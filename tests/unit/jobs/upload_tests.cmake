# Tests of scene_store and sha256.
bo_add_test(test_sha256 SOURCES test_sha256.c LIBS bvhopt_jobs LABELS unit TIMEOUT 60)

# The scene store builds its test tars itself with libarchive's writer, in temp folders.
bo_add_test(test_scene_store SOURCES test_scene_store.c LIBS bvhopt_jobs PkgConfig::BO_ARCHIVE
    LABELS unit TIMEOUT 60)
# mkdtemp, mkfifo, symlink and nftw-free folder walks are POSIX.
target_compile_definitions(test_scene_store PRIVATE _POSIX_C_SOURCE=200809L)
