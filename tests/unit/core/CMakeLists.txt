foreach(t aabb mesh build build_binned cost degenerate scene optimize_checkpoint)
    bo_add_test(test_core_${t} SOURCES test_${t}.c LIBS bvhopt_core LABELS unit TIMEOUT 120)
endforeach()

# The tree as a file: round trips of every builder and corruption at every byte.
# White-box for the depth cap: a caterpillar tree by hand (caterpillar.h).
bo_add_test(test_core_bvh_file SOURCES test_bvh_file.c LIBS bvhopt_core LABELS unit TIMEOUT 60)
target_include_directories(test_core_bvh_file PRIVATE ${CMAKE_SOURCE_DIR}/core/src)

# White-box: the optimizer test also checks the reinsertion search against an
# exhaustive one, through core's private header.
bo_add_test(test_core_optimize SOURCES test_optimize.c LIBS bvhopt_core LABELS unit threads TIMEOUT 300)
target_include_directories(test_core_optimize PRIVATE ${CMAKE_SOURCE_DIR}/core/src)

# The ray sample's prices on 1, 2 and 3 threads (the TSan stage runs it).
bo_add_test(test_core_ray_sample SOURCES test_ray_sample.c LIBS bvhopt_core LABELS unit threads
    TIMEOUT 120)

# White-box: the SAH-EP objective's end-point grid against brute force, through core's
# private headers.
bo_add_test(test_core_optimize_endpoints SOURCES test_optimize_endpoints.c LIBS bvhopt_core
    LABELS unit threads TIMEOUT 300)
target_include_directories(test_core_optimize_endpoints PRIVATE ${CMAKE_SOURCE_DIR}/core/src)

# White-box: the raycaster test builds a deep caterpillar tree through the private header.
# Every case at five widths and instruction sets: about 8 minutes under ThreadSanitizer.
bo_add_test(test_core_raycast SOURCES test_raycast.c LIBS bvhopt_core LABELS unit threads
    TIMEOUT 900)
target_include_directories(test_core_raycast PRIVATE ${CMAKE_SOURCE_DIR}/core/src)

# White-box like test_core_raycast (a deep caterpillar tree): packets against single rays.
bo_add_test(test_core_raycast_packet SOURCES test_raycast_packet.c LIBS bvhopt_core
    LABELS unit threads TIMEOUT 300)
target_include_directories(test_core_raycast_packet PRIVATE ${CMAKE_SOURCE_DIR}/core/src)

# White-box: POV-Ray's triangle numerics (tri_povray.c) through core's private header.
bo_add_test(test_core_tri_povray SOURCES test_tri_povray.c LIBS bvhopt_core LABELS unit
    TIMEOUT 60)
target_include_directories(test_core_tri_povray PRIVATE ${CMAKE_SOURCE_DIR}/core/src)

# White-box: the parallel builders against one thread, with tiny thresholds set through
# core's private header so that the team paths run on small inputs too.
bo_add_test(test_core_build_parallel SOURCES test_build_parallel.c LIBS bvhopt_core
    LABELS unit threads TIMEOUT 600)
target_include_directories(test_core_build_parallel PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
