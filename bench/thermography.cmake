# Thermography import benchmark: frames/s of import + conversion + ROI per format, one core.
add_executable(thermography_bench ${CMAKE_CURRENT_SOURCE_DIR}/thermography_bench.cpp)
target_link_libraries(thermography_bench PRIVATE drumlab::thermography drumlab::core)
drumlab_set_warnings(thermography_bench)
# CharLS JPEG-LS decode on its own vs the whole CSQ frame read, real and synthetic recordings.
add_executable(thermography_charls ${CMAKE_CURRENT_SOURCE_DIR}/thermography_charls.cpp)
target_link_libraries(thermography_charls PRIVATE drumlab::thermography drumlab::core PkgConfig::CHARLS)
target_compile_definitions(thermography_charls PRIVATE DRUMLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
drumlab_set_warnings(thermography_charls)
