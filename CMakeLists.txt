cmake_minimum_required(VERSION 3.20)
project(bvhopt VERSION 0.1.0 LANGUAGES C CXX)

option(BO_WERROR "Treat warnings as errors" OFF)
option(BO_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
set(BO_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined or thread")
set(BO_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH
    "Team data folder (scenes, docs); tests that need it skip when it is absent")

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

include(cmake/warnings.cmake)
include(cmake/sanitizers.cmake)
# libFuzzer only steers by coverage of code built with -fsanitize=fuzzer-no-link: without
# this, only the fuzz target's own file is instrumented and the libraries look flat.
if(BO_FUZZ)
    add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)

enable_testing()
include(cmake/tests.cmake)

add_subdirectory(core)
add_subdirectory(scenes)
add_subdirectory(jobs)
add_subdirectory(service)
add_subdirectory(tests)
add_subdirectory(bench)
