file(GLOB DRUMLAB_THERMOGRAPHY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
drumlab_add_library(thermography SOURCES ${DRUMLAB_THERMOGRAPHY_SOURCES}
  PUBLIC_LIBS drumlab::core
  PRIVATE_LIBS drumlab::h5 OpenMP::OpenMP_CXX opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::CHARLS PkgConfig::LIBDEFLATE)
option(DRUMLAB_BUILD_FUZZ "Build the thermography libFuzzer targets (clang++)" OFF)
if(DRUMLAB_BUILD_FUZZ)
  # Coverage instrumentation for libFuzzer; ASan/UBSan come from DRUMLAB_SANITIZE=ON.
  target_compile_options(drumlab_thermography PRIVATE -fsanitize=fuzzer-no-link)
endif()
