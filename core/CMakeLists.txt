# bvhopt_core: C11, libc + libm + pthreads only. No file I/O, printing or JSON.
add_library(bvhopt_core STATIC
    src/status.c
    src/aabb.c
    src/mesh.c
    src/bvh.c
    src/bvh_validate.c
    src/bvh_file.c
    src/bvh_file_decode.c
    src/build.c
    src/build_select.c
    src/build_median.c
    src/build_sweep.c
    src/build_sweep_team.c
    src/build_binned.c
    src/build_binned_team.c
    src/build_team.c
    src/build_tree.c
    src/cost_sah.c
    src/collapse.c
    src/optimize.c
    src/optimize_select.c
    src/optimize_insert.c
    src/optimize_trace.c
    src/optimize_parallel.c
    src/optimize_endpoints.c
    src/mat4.c
    src/camera.c
    src/scene.c
    src/scene_check.c
    src/scene_flatten.c
    src/raycast.c
    src/raycast_traverse.c
    src/raycast_traverse2.c
    src/raycast_traverse4.c
    src/raycast_traverse8_sse2.c
    src/raycast_traverse8_avx2.c
    src/raycast_traverse8_avx512.c
    src/raycast_batch.c
    src/raycast_keys.c
    src/raycast_packet.c
    src/raycast_packet_batch.c
    src/raycast_packet_sse2.c
    src/raycast_packet_avx2.c
    src/tri_watertight.c
    src/tri_povray.c
    src/tri_povray_tree.c
    src/render.c
    src/render_trace.c
    src/render_image.c
    src/ray_sample.c
    src/ray_sample_trace.c
)
target_include_directories(bvhopt_core PUBLIC include PRIVATE src)
target_link_libraries(bvhopt_core PUBLIC m Threads::Threads PRIVATE bo_warnings)

# The 8-wide kernels for each instruction set, chosen at run time by the CPU's features
# (ray__isa_best). Contraction stays off: a fused multiply-add would round differently
# from the baseline kernels, and every kernel must give the same hits.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
    set_source_files_properties(src/raycast_traverse8_avx2.c PROPERTIES
        COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
    set_source_files_properties(src/raycast_traverse8_avx512.c PROPERTIES
        COMPILE_OPTIONS "-mavx512f;-mavx512vl;-ffp-contract=off")
    set_source_files_properties(src/raycast_packet_avx2.c PROPERTIES
        COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
endif()
