# Solver benchmarks (programs, not tests).
add_executable(solver_drum_bench ${CMAKE_CURRENT_LIST_DIR}/solver_drum_bench.cpp)
target_link_libraries(solver_drum_bench PRIVATE drumlab::solver drumlab::core spdlog::spdlog fmt::fmt)
drumlab_set_warnings(solver_drum_bench)
# Thermal benchmarks and validation runs (issue 4).
add_executable(solver_thermal_bench ${CMAKE_CURRENT_LIST_DIR}/solver_thermal_bench.cpp)
target_link_libraries(solver_thermal_bench PRIVATE drumlab::solver drumlab::core spdlog::spdlog fmt::fmt)
drumlab_set_warnings(solver_thermal_bench)
