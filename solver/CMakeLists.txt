file(GLOB DRUMLAB_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
drumlab_add_library(solver SOURCES ${DRUMLAB_SOLVER_SOURCES}
  PUBLIC_LIBS drumlab::core
  PRIVATE_LIBS drumlab::h5 OpenMP::OpenMP_CXX fmt::fmt spdlog::spdlog)
