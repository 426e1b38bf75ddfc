# Solver tests. Thermal tests (hand-made frames, no DEM):
drumlab_add_test(solver_thermal_network_test SOURCES thermal_network_test.cpp LIBS drumlab::solver drumlab::core)
drumlab_add_test(solver_thermal_window_test SOURCES thermal_window_test.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
# Mechanics tests (DEM engine, contact law, walls, drum): one executable per file.
foreach(name contact_law_test contact_model_test dem_mechanics_test dem_drum_test)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    drumlab_add_test(solver_${name} SOURCES ${name}.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
  endif()
endforeach()
# Heat generation through the DEM engine's frames into the thermal model.
drumlab_add_test(solver_thermal_generation_test SOURCES thermal_generation_test.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
# solver::Run end to end on a tiny bed.
drumlab_add_test(solver_thermal_run_test SOURCES thermal_run_test.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
