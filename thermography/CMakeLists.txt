file(GLOB DRUMLAB_THERMOGRAPHY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
drumlab_add_library(thermography SOURCES ${DRUMLAB_THERMOGRAPHY_SOURCES}
  PUBLIC_LIBS drumlab::core
  PRIVATE_LIBS drumlab::h5 opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::CHARLS)
