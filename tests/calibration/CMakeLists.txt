drumlab_add_test(calibration_job_test SOURCES job_test.cpp LIBS drumlab::calibration drumlab::core)
drumlab_add_test(calibration_lambda_test SOURCES lambda_test.cpp LIBS drumlab::calibration drumlab::core Eigen3::Eigen)
drumlab_add_test(calibration_calibrate_test SOURCES calibrate_test.cpp
                 LIBS drumlab::calibration drumlab::core drumlab::h5 nlohmann_json::nlohmann_json)
drumlab_add_test(calibration_emulator_test SOURCES emulator_test.cpp LIBS drumlab::calibration drumlab::core)
# Internals (the Halton design, the response-surface uncertainty) are tested through calibration/src.
target_include_directories(calibration_lambda_test PRIVATE ${PROJECT_SOURCE_DIR}/calibration/src)
target_include_directories(calibration_calibrate_test PRIVATE ${PROJECT_SOURCE_DIR}/calibration/src)
if(DRUMLAB_WITH_MPI)
  # Two ranks on one machine (issue 6 item 5); root in containers needs OpenMPI's explicit consent.
  add_executable(calibration_mpi_farm_test mpi_farm_test.cpp)
  target_link_libraries(calibration_mpi_farm_test PRIVATE drumlab::calibration drumlab::core)
  set_target_properties(calibration_mpi_farm_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  drumlab_set_warnings(calibration_mpi_farm_test)
  add_test(NAME CalibrationMpiFarm.TwoRanksMatchOneProcess
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe
                   $<TARGET_FILE:calibration_mpi_farm_test>)
  set_tests_properties(CalibrationMpiFarm.TwoRanksMatchOneProcess PROPERTIES
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1" TIMEOUT 120)
  if(DRUMLAB_SANITIZE)
    # OpenMPI's plugins keep allocations until exit (LeakSanitizer reports them from libmpi,
    # libopen-pal and unloaded MCA modules, none from drumlab); address and UB checks stay on.
    set_property(TEST CalibrationMpiFarm.TwoRanksMatchOneProcess APPEND PROPERTY ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
  endif()
endif()
drumlab_add_test(calibration_emulator_calibration_test SOURCES emulator_calibration_test.cpp
                 LIBS drumlab::calibration drumlab::core nlohmann_json::nlohmann_json)
# A stored window's bed frames rendered through the camera geometry (a tiny DEM run).
drumlab_add_test(calibration_bed_render_test SOURCES bed_render_test.cpp
                 LIBS drumlab::calibration drumlab::thermography drumlab::core)
