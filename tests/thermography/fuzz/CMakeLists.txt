# libFuzzer targets, one per row of the format table (the list: thermography/formats.cmake;
# DRUMLAB_BUILD_FUZZ=ON, clang++ required; see docs/thermography.md for the commands and the
# recorded runs). Each runs the row's fuzz body (fuzz_format.cpp) and accepts success or
# InputError; any other exception, crash or sanitizer report is a finding.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DRUMLAB_BUILD_FUZZ needs clang++ (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
include(${PROJECT_SOURCE_DIR}/thermography/formats.cmake)
foreach(target ${DRUMLAB_THERMOGRAPHY_FORMATS})
  add_executable(fuzz_thermography_${target} fuzz_format.cpp)
  target_compile_definitions(fuzz_thermography_${target} PRIVATE DRUMLAB_FUZZ_TARGET="${target}")
  target_include_directories(fuzz_thermography_${target} PRIVATE ${PROJECT_SOURCE_DIR}/thermography/src)
  target_link_libraries(fuzz_thermography_${target} PRIVATE drumlab::thermography drumlab::core)
  target_compile_options(fuzz_thermography_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_thermography_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(fuzz_thermography_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
# Seed corpora: small synthetic files from the writers.
add_executable(fuzz_thermography_seeds make_seeds.cpp)
target_include_directories(fuzz_thermography_seeds PRIVATE ${PROJECT_SOURCE_DIR}/thermography/src)
target_link_libraries(fuzz_thermography_seeds PRIVATE drumlab::thermography drumlab::core)
target_link_options(fuzz_thermography_seeds PRIVATE -fsanitize=address,undefined)
set_target_properties(fuzz_thermography_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
