cmake_minimum_required(VERSION 3.25)
project(drumlab VERSION 0.1.0 LANGUAGES C CXX)

option(DRUMLAB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DRUMLAB_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(DRUMLAB_WERROR "Treat compiler warnings as errors" OFF)
option(DRUMLAB_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The executable lands at build/drumlab, as the README promises.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(DrumlabDependencies)
include(DrumlabFunctions)

# The version is baked into the binaries so every result records it; the git commit is taken at
# every build (cmake/GitDescribe.cmake, target drumlab_git_describe in core/).

if(DRUMLAB_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(core)
add_subdirectory(h5)
add_subdirectory(solver)
add_subdirectory(thermography)
add_subdirectory(calibration)
add_subdirectory(diagnosis)
add_subdirectory(reports)
add_subdirectory(cli)
if(DRUMLAB_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(DRUMLAB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
