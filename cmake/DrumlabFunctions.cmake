# drumlab_add_library(NAME module SOURCES ... [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# Builds drumlab_<module> with alias drumlab::<module>; public headers live in <module>/include.
function(drumlab_add_library module)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  if(NOT ARG_SOURCES)
    message(STATUS "drumlab: module '${module}' has no sources yet; target not created")
    return()
  endif()
  add_library(drumlab_${module} STATIC ${ARG_SOURCES})
  add_library(drumlab::${module} ALIAS drumlab_${module})
  target_include_directories(drumlab_${module}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(drumlab_${module} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  drumlab_set_warnings(drumlab_${module})
endfunction()

function(drumlab_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(DRUMLAB_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(DRUMLAB_SANITIZE)
    target_compile_options(${target} PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer
                                            -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
endfunction()

# drumlab_add_test(NAME SOURCES ... LIBS ... [LABELS ...]): one GoogleTest executable registered
# with ctest, its tests carrying LABELS (ctest -L). DRUMLAB_SHARED_DIR points tests at ../shared
# (real camera files); tests skip when it is absent.
function(drumlab_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  set(properties ENVIRONMENT "OMP_NUM_THREADS=2")
  if(ARG_LABELS)
    list(APPEND properties LABELS "${ARG_LABELS}")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    DRUMLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DRUMLAB_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    DRUMLAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  drumlab_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST TEST_PREFIX "${name}."
                       WORKING_DIRECTORY ${PROJECT_BINARY_DIR}/tests
                       PROPERTIES ${properties})
endfunction()
