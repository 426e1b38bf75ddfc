drumlab_add_library(calibration
  SOURCES src/bed_render.cpp src/dem_mechanics.cpp src/driver.cpp src/emulated_model.cpp src/emulator_calibration.cpp
          src/evaluation_log.cpp src/evaluator.cpp src/forward_model.cpp src/job.cpp src/mpi_farm.cpp src/objective.cpp
          src/problem.cpp src/residual.cpp src/results_output.cpp src/solver_model.cpp src/store.cpp src/synth.cpp src/uncertainty.cpp
  PUBLIC_LIBS drumlab::core drumlab::solver drumlab::thermography nlohmann_json::nlohmann_json
  PRIVATE_LIBS drumlab::h5 ${NLOPT_LIBRARIES} OpenMP::OpenMP_CXX Eigen3::Eigen spdlog::spdlog fmt::fmt)

# Design, emulators and MCMC for the emulator-based calibration (issue 25); GSL gives the Sobol'
# sequence and the FFT of the autocorrelation time.
target_sources(drumlab_calibration PRIVATE src/design.cpp src/emulator.cpp src/ensemble_sampler.cpp)
target_link_libraries(drumlab_calibration PRIVATE GSL::gsl)

# MPI farming of evaluations (issue 6 item 5): on when an MPI implementation is found.
find_package(MPI QUIET COMPONENTS CXX)
option(DRUMLAB_WITH_MPI "Farm calibration evaluations out to MPI ranks" ${MPI_CXX_FOUND})
if(DRUMLAB_WITH_MPI)
  if(NOT MPI_CXX_FOUND)
    message(FATAL_ERROR "drumlab: DRUMLAB_WITH_MPI=ON but no MPI found (Debian: libopenmpi-dev openmpi-bin)")
  endif()
  target_link_libraries(drumlab_calibration PUBLIC MPI::MPI_CXX)
  target_compile_definitions(drumlab_calibration PUBLIC DRUMLAB_WITH_MPI=1)
endif()
