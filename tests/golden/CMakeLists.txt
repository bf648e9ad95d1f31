# Golden scene tests: one CTest test per case folder under scenes/valid and scenes/invalid
# (jansson style). Expectations change only through `golden_scene ... --update-golden`,
# run by hand; CI never passes it.
add_executable(golden_scene golden_scene.c scene_json.c)
target_link_libraries(golden_scene PRIVATE bo_test_harness bvhopt_scenes PkgConfig::BO_JANSSON)

foreach(kind valid invalid)
    file(GLOB _cases LIST_DIRECTORIES true CONFIGURE_DEPENDS
        ${CMAKE_CURRENT_SOURCE_DIR}/scenes/${kind}/*)
    foreach(dir ${_cases})
        if(IS_DIRECTORY ${dir})
            get_filename_component(name ${dir} NAME)
            add_test(NAME golden_scene_${kind}_${name} COMMAND golden_scene ${kind} ${dir})
            set_tests_properties(golden_scene_${kind}_${name} PROPERTIES TIMEOUT 30
                LABELS golden)
        endif()
    endforeach()
endforeach()
