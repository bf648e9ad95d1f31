# bvhopt_core: C11, libc + libm + pthreads only. No file I/O, printing or JSON.
add_library(bvhopt_core STATIC
    src/status.c
    src/aabb.c
    src/mesh.c
    src/bvh.c
    src/bvh_validate.c
    src/build.c
    src/build_select.c
    src/build_median.c
    src/build_sweep.c
    src/build_binned.c
    src/cost_sah.c
    src/collapse.c
    src/optimize.c
    src/optimize_select.c
    src/optimize_insert.c
    src/optimize_trace.c
    src/optimize_parallel.c
    src/mat4.c
    src/camera.c
    src/scene.c
    src/scene_check.c
    src/scene_flatten.c
    src/raycast.c
    src/raycast_traverse.c
    src/raycast_traverse4.c
    src/raycast_batch.c
    src/tri_watertight.c
    src/tri_povray.c
    src/tri_povray_tree.c
    src/render.c
    src/render_trace.c
    src/render_image.c
)
target_include_directories(bvhopt_core PUBLIC include PRIVATE src)
target_link_libraries(bvhopt_core PUBLIC m Threads::Threads PRIVATE bo_warnings)
