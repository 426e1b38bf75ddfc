# The solver: DEM engine, the drum simulation, the contact models and the thermal models.
set(DRUMLAB_SOLVER_SOURCES
  src/config.cpp
  src/contact/damping_thornton.cpp
  src/contact/damping_tsuji.cpp
  src/contact/normal_hertz.cpp
  src/contact/registry.cpp
  src/effects/registry.cpp
  src/dem_blowup.cpp
  src/dem_engine.cpp
  src/dem_fill.cpp
  src/dem_model.cpp
  src/dem_neighbours.cpp
  src/dem_spatial_order.cpp
  src/dem_step.cpp
  src/dem_thread_team.cpp
  src/dem_simulation.cpp
  src/dem_simulation_restart.cpp
  src/ensemble.cpp
  src/observables.cpp
  src/run.cpp
  src/run_restart.cpp
  src/snapshot_output.cpp
  src/stl.cpp
  src/thermal_conduction.cpp
  src/thermal_io.cpp
  src/thermal_lumped.cpp
  src/thermal_network.cpp
  src/thermal_window.cpp
)
drumlab_add_library(solver SOURCES ${DRUMLAB_SOLVER_SOURCES}
  PUBLIC_LIBS drumlab::core
  PRIVATE_LIBS drumlab::h5 OpenMP::OpenMP_CXX fmt::fmt spdlog::spdlog)
# The DEM kernel never reads errno: without it, std::sqrt is the bare instruction (no error branch
# per call), the same results (issue 26).
set_source_files_properties(src/dem_blowup.cpp src/dem_engine.cpp src/dem_model.cpp src/dem_neighbours.cpp
                            src/dem_spatial_order.cpp src/dem_step.cpp src/dem_thread_team.cpp
                            PROPERTIES COMPILE_OPTIONS -fno-math-errno)
