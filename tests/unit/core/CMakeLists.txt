foreach(t aabb mesh build cost degenerate)
    bo_add_test(test_core_${t} SOURCES test_${t}.c LIBS bvhopt_core LABELS unit TIMEOUT 120)
endforeach()
