drumlab_add_library(reports SOURCES src/conditions.cpp src/figures.cpp src/metrics.cpp src/report.cpp src/results.cpp
                                    src/section_builder.cpp src/section_common.cpp src/calibration_figures.cpp
                                    src/section_summary.cpp src/section_measured.cpp src/section_comparison.cpp
                                    src/section_particles.cpp src/section_heat.cpp src/section_calibration.cpp
                                    src/section_emulator.cpp src/section_diagnosis.cpp src/section_metadata.cpp
  PUBLIC_LIBS drumlab::core drumlab::calibration drumlab::diagnosis
  PRIVATE_LIBS drumlab::h5 fmt::fmt)
