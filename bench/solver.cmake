# Solver benchmarks (programs, not tests).
add_executable(solver_drum_bench ${CMAKE_CURRENT_LIST_DIR}/solver_drum_bench.cpp)
target_link_libraries(solver_drum_bench PRIVATE drumlab::solver drumlab::core spdlog::spdlog fmt::fmt)
drumlab_set_warnings(solver_drum_bench)
# Thermal benchmarks and validation runs (issue 4).
add_executable(solver_thermal_bench ${CMAKE_CURRENT_LIST_DIR}/solver_thermal_bench.cpp)
target_link_libraries(solver_thermal_bench PRIVATE drumlab::solver drumlab::core spdlog::spdlog fmt::fmt)
drumlab_set_warnings(solver_thermal_bench)
# The cache line's round trip between cpus 0 and 1, printed beside the load by the speed scripts.
add_executable(bench_core_round_trip ${CMAKE_CURRENT_LIST_DIR}/core_round_trip.cpp)
find_package(Threads REQUIRED)
target_link_libraries(bench_core_round_trip PRIVATE Threads::Threads)
drumlab_set_warnings(bench_core_round_trip)
