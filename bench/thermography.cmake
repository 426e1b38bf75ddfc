# Thermography import benchmark: frames/s of import + conversion + ROI per format, one core.
add_executable(thermography_bench ${CMAKE_CURRENT_SOURCE_DIR}/thermography_bench.cpp)
target_link_libraries(thermography_bench PRIVATE drumlab::thermography drumlab::core)
drumlab_set_warnings(thermography_bench)
