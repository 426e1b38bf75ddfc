# Solver tests. Thermal tests (hand-made frames, no DEM):
drumlab_add_test(solver_thermal_network_test SOURCES thermal_network_test.cpp LIBS drumlab::solver drumlab::core)
target_include_directories(solver_thermal_network_test PRIVATE ${PROJECT_SOURCE_DIR}/solver/src)  # contact_law.h
drumlab_add_test(solver_thermal_window_test SOURCES thermal_window_test.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
# Mechanics tests (DEM engine, contact law, walls, drum): one executable per file.
# They test the engine and the contact law, which are internal (solver/src).
foreach(name contact_model_test dem_mechanics_test dem_drum_test dem_threads_test)
  drumlab_add_test(solver_${name} SOURCES ${name}.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
  target_include_directories(solver_${name} PRIVATE ${PROJECT_SOURCE_DIR}/solver/src)
endforeach()
# Heat generation through the DEM engine's frames into the thermal model.
drumlab_add_test(solver_thermal_generation_test SOURCES thermal_generation_test.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
target_include_directories(solver_thermal_generation_test PRIVATE ${PROJECT_SOURCE_DIR}/solver/src)
# solver::Run end to end on a tiny bed.
drumlab_add_test(solver_thermal_run_test SOURCES thermal_run_test.cpp LIBS drumlab::solver drumlab::core drumlab::h5)
# ParaView's default (XDMF 3) and legacy (XDMF 2) readers on the snapshot files, when ParaView's
# pvbatch is installed (Debian: paraview python3-paraview); skipped otherwise.
find_program(DRUMLAB_PVBATCH pvbatch)
if(DRUMLAB_PVBATCH AND TARGET drumlab)
  add_test(NAME Solver.ParaViewReadsTheSnapshots
           COMMAND ${DRUMLAB_PVBATCH} ${CMAKE_CURRENT_SOURCE_DIR}/paraview_snapshots.py $<TARGET_FILE:drumlab>
                   ${PROJECT_SOURCE_DIR}/data/paper/drum.toml ${CMAKE_CURRENT_BINARY_DIR})
endif()
