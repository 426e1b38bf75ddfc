drumlab_add_library(reports SOURCES src/conditions.cpp src/figures.cpp src/metrics.cpp src/report.cpp src/results.cpp
                                    src/sections.cpp
  PUBLIC_LIBS drumlab::core drumlab::calibration drumlab::diagnosis
  PRIVATE_LIBS drumlab::h5 fmt::fmt)
