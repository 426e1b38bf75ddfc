drumlab_add_test(cli_test SOURCES cli_test.cpp LIBS drumlab::core)
add_dependencies(cli_test drumlab)
# Every documented job shape through reproduce (issue 27 item 2).
drumlab_add_test(cli_job_shapes_test SOURCES job_shapes_test.cpp
                 LIBS drumlab::thermography drumlab::core nlohmann_json::nlohmann_json)
add_dependencies(cli_job_shapes_test drumlab)
drumlab_add_test(cli_import_test SOURCES import_contract_test.cpp LIBS drumlab::thermography drumlab::core)
add_dependencies(cli_import_test drumlab)
# simulate --resume: kills drumlab processes and resumes them, so it runs the executable.
drumlab_add_test(cli_resume_test SOURCES resume_test.cpp
                 LIBS drumlab::h5 drumlab::core nlohmann_json::nlohmann_json hdf5::hdf5)
add_dependencies(cli_resume_test drumlab)
if(DRUMLAB_WITH_MPI)
  drumlab_add_test(cli_mpi_test SOURCES mpi_test.cpp LIBS drumlab::core)
  add_dependencies(cli_mpi_test drumlab)
  target_compile_definitions(cli_mpi_test PRIVATE DRUMLAB_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
# The executable is run through tests/robustness/run_drumlab.h.
foreach(t cli_test cli_job_shapes_test cli_import_test cli_resume_test)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/tests/robustness)
endforeach()
if(DRUMLAB_WITH_MPI)
  target_include_directories(cli_mpi_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/robustness)
endif()
