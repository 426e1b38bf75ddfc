drumlab_add_test(calibration_job_test SOURCES job_test.cpp LIBS drumlab::calibration drumlab::core)
drumlab_add_test(calibration_lambda_test SOURCES lambda_test.cpp LIBS drumlab::calibration drumlab::core)
drumlab_add_test(calibration_calibrate_test SOURCES calibrate_test.cpp
                 LIBS drumlab::calibration drumlab::core drumlab::h5 nlohmann_json::nlohmann_json)
drumlab_add_test(calibration_diagnose_test SOURCES diagnose_test.cpp
                 LIBS drumlab::calibration drumlab::solver drumlab::core nlohmann_json::nlohmann_json)
