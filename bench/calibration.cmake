# Calibration benchmarks (programs, not tests).
add_executable(calibration_fit_bench ${CMAKE_CURRENT_SOURCE_DIR}/calibration_fit.cpp)
target_link_libraries(calibration_fit_bench PRIVATE drumlab::calibration drumlab::solver drumlab::core
                                                    nlohmann_json::nlohmann_json)
drumlab_set_warnings(calibration_fit_bench)
add_executable(calibration_withheld_bench ${CMAKE_CURRENT_SOURCE_DIR}/calibration_withheld.cpp)
target_include_directories(calibration_withheld_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
target_compile_definitions(calibration_withheld_bench PRIVATE DRUMLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(calibration_withheld_bench PRIVATE drumlab::diagnosis drumlab::calibration drumlab::solver
                                                         drumlab::thermography drumlab::core nlohmann_json::nlohmann_json)
drumlab_set_warnings(calibration_withheld_bench)
# Issue 28: the proposed next measurement, synthesised from the truth, must collapse a set verdict.
add_executable(diagnosis_next_measurement_bench ${CMAKE_CURRENT_SOURCE_DIR}/diagnosis_next_measurement.cpp)
target_include_directories(diagnosis_next_measurement_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
target_link_libraries(diagnosis_next_measurement_bench PRIVATE drumlab::diagnosis drumlab::calibration drumlab::solver
                                                               drumlab::core nlohmann_json::nlohmann_json)
drumlab_set_warnings(diagnosis_next_measurement_bench)
# Issue 25: a stored window's flow observables through the model's camera path and the particles' own.
add_executable(calibration_bed_paths ${CMAKE_CURRENT_SOURCE_DIR}/calibration_bed_paths.cpp)
target_link_libraries(calibration_bed_paths PRIVATE drumlab::calibration drumlab::solver drumlab::core)
drumlab_set_warnings(calibration_bed_paths)
