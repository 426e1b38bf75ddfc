add_executable(drumlab
  main.cpp
  cmd_calibrate.cpp cmd_config.cpp cmd_diagnose.cpp cmd_import.cpp cmd_report.cpp cmd_reproduce.cpp
  cmd_simulate.cpp cmd_synth.cpp cmd_synth_experiment.cpp cmd_synth_frames.cpp cmd_thermography.cpp pipeline.cpp)
target_link_libraries(drumlab PRIVATE drumlab::core drumlab::h5 CLI11::CLI11 spdlog::spdlog fmt::fmt)
foreach(module solver thermography calibration diagnosis reports)
  if(TARGET drumlab::${module})
    target_link_libraries(drumlab PRIVATE drumlab::${module})
  endif()
endforeach()
drumlab_set_warnings(drumlab)
# `drumlab reproduce` finds the embedded dataset of this source tree from any working directory.
target_compile_definitions(drumlab PRIVATE DRUMLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
