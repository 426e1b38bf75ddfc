# libFuzzer targets, one per binary format (DRUMLAB_BUILD_FUZZ=ON, clang++ required; see
# docs/thermography.md for the commands and the recorded runs). Each accepts success or
# InputError; any other exception, crash or sanitizer report is a finding.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DRUMLAB_BUILD_FUZZ needs clang++ (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
foreach(target flir_jpeg seq csq tlinear_tiff tlinear_png csv)
  add_executable(fuzz_thermography_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_thermography_${target} PRIVATE drumlab::thermography drumlab::core)
  target_compile_options(fuzz_thermography_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_thermography_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(fuzz_thermography_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
# Seed corpora: small synthetic files from the writers.
add_executable(fuzz_thermography_seeds make_seeds.cpp)
target_link_libraries(fuzz_thermography_seeds PRIVATE drumlab::thermography drumlab::core)
target_link_options(fuzz_thermography_seeds PRIVATE -fsanitize=address,undefined)
set_target_properties(fuzz_thermography_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
