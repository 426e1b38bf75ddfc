# Hostile input, faults and concurrent use (issue 15): every test here is labelled `robustness`
# (ctest -L robustness). Each file holds the cases of one module.
find_package(pugixml QUIET)
if(pugixml_FOUND)
  drumlab_add_test(robustness_reports_test SOURCES reports_test.cpp
                   LIBS drumlab::reports drumlab::h5 drumlab::core fmt::fmt pugixml::pugixml
                   LABELS robustness)
  target_include_directories(robustness_reports_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/reports)
endif()
drumlab_add_test(robustness_core_test SOURCES core_test.cpp LIBS drumlab::core fmt::fmt LABELS robustness)
drumlab_add_test(robustness_thermography_test SOURCES thermography_test.cpp
                 LIBS drumlab::thermography drumlab::core LABELS robustness)
drumlab_add_test(robustness_disk_full_test SOURCES disk_full_test.cpp LIBS drumlab::thermography drumlab::h5 drumlab::core
                 LABELS robustness)
add_dependencies(robustness_disk_full_test drumlab)
drumlab_add_test(robustness_cli_test SOURCES cli_test.cpp LIBS drumlab::thermography drumlab::core fmt::fmt
                 LABELS robustness)
add_dependencies(robustness_cli_test drumlab)
drumlab_add_test(robustness_config_test SOURCES config_test.cpp
                 LIBS drumlab::calibration drumlab::solver drumlab::core fmt::fmt LABELS robustness)
drumlab_add_test(robustness_hostile_test SOURCES hostile_test.cpp
                 LIBS drumlab::calibration drumlab::thermography drumlab::h5 drumlab::core fmt::fmt LABELS robustness)
add_dependencies(robustness_hostile_test drumlab)
# The hostile campaign's robustness subset (bench/hostile/campaign.py --subset ci: a few cases of
# every family, about a minute on 2 cores): fails on a crash, hang, memory, silent wrong result or a
# refusal that names nothing. Needs Python >= 3.11 (tomllib). Not in a sanitizer build: each case
# runs under an address-space limit (ulimit -v) to catch unbounded allocations, and AddressSanitizer
# cannot map its shadow memory under one; the Release build runs it.
find_package(Python3 3.11 COMPONENTS Interpreter QUIET)
if(DRUMLAB_SANITIZE)
  message(STATUS "robustness_campaign_ci: not in a sanitizer build (the campaign's address-space limit)")
elseif(Python3_Interpreter_FOUND)
  add_test(NAME robustness_campaign_ci
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/bench/hostile/campaign.py $<TARGET_FILE:drumlab>
                   ${CMAKE_CURRENT_BINARY_DIR}/campaign-ci --subset ci)
  set_tests_properties(robustness_campaign_ci PROPERTIES LABELS "robustness;campaign" TIMEOUT 300
                       ENVIRONMENT "OMP_NUM_THREADS=2")
else()
  message(STATUS "robustness_campaign_ci: no Python >= 3.11, the campaign's subset is not registered")
endif()
