drumlab_add_library(h5
  SOURCES src/h5.cpp src/experiments.cpp
  PUBLIC_LIBS drumlab::core
  PRIVATE_LIBS hdf5::hdf5 hdf5::hdf5_hl fmt::fmt)
