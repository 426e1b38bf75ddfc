drumlab_add_library(calibration
  SOURCES src/bed_render.cpp src/calibrate.cpp src/dem_mechanics.cpp src/forward_model.cpp src/job.cpp src/mpi_farm.cpp
          src/objective.cpp src/residual.cpp src/solver_model.cpp src/synth.cpp
  PUBLIC_LIBS drumlab::core drumlab::solver drumlab::thermography nlohmann_json::nlohmann_json
  PRIVATE_LIBS drumlab::h5 ${NLOPT_LIBRARIES} OpenMP::OpenMP_CXX Eigen3::Eigen spdlog::spdlog fmt::fmt)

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
