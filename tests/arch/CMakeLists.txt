add_test(NAME test_arch_layering
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(test_arch_layering PROPERTIES TIMEOUT 30 LABELS unit)

# The checker must catch what it is for: run it on a copy of the tree with one
# upward include planted, and expect failure.
add_test(NAME test_arch_layering_catches_violation
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_layering_selftest.sh
            ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(test_arch_layering_catches_violation PROPERTIES TIMEOUT 30 LABELS unit)

add_test(NAME test_arch_dockerfile
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_dockerfile.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(test_arch_dockerfile PROPERTIES TIMEOUT 30 LABELS unit)

add_test(NAME test_arch_no_oiio_link
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_no_oiio_link.sh $<TARGET_FILE:bvhopt>
            $<TARGET_FILE:bvhopt_imageio>)
set_tests_properties(test_arch_no_oiio_link PROPERTIES TIMEOUT 30 LABELS unit)
