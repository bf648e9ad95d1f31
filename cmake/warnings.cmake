# bo_warnings: the warning set every project target links (INTERFACE, as pbrt does).
add_library(bo_warnings INTERFACE)
target_compile_options(bo_warnings INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow -Wformat=2 -Wimplicit-fallthrough -Wundef
    $<$<COMPILE_LANGUAGE:C>:-Wstrict-prototypes -Wmissing-prototypes -Wold-style-definition
                            -Wvla -Wdouble-promotion -Wfloat-conversion>)
if(BO_WERROR)
    target_compile_options(bo_warnings INTERFACE -Werror)
endif()
