drumlab_add_test(diagnosis_diagnose_test SOURCES diagnose_test.cpp
                 LIBS drumlab::diagnosis drumlab::calibration drumlab::solver drumlab::core nlohmann_json::nlohmann_json)
# The paper-scale stand-in mechanics the calibration tests share (paper_mechanics.h).
target_include_directories(diagnosis_diagnose_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
