# Parse speed of a big mesh2. `slow` label: excluded from the default run (timing on a
# shared CI machine is noisy); run with ctest -L slow. The issue's target is 50 MB/s.
add_executable(parse_speed parse_speed.c)
target_link_libraries(parse_speed PRIVATE bo_warnings bvhopt_scenes m)
add_test(NAME perf_scene_parse_speed COMMAND parse_speed 224 50)
set_tests_properties(perf_scene_parse_speed PROPERTIES TIMEOUT 120 LABELS slow)
