# Sim-to-real gap diagnosis (issue 17 item 1): its own module above calibration, one source per job.
drumlab_add_library(diagnosis
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/effect_catalogue.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/candidate_fit.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/uncertainty.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/signatures.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/verdict.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/next_measurement.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/output.cpp
  PUBLIC_LIBS drumlab::calibration drumlab::solver drumlab::core nlohmann_json::nlohmann_json
  PRIVATE_LIBS ${NLOPT_LIBRARIES} OpenMP::OpenMP_CXX Eigen3::Eigen)
