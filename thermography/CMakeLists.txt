include(${CMAKE_CURRENT_SOURCE_DIR}/formats.cmake)
set(DRUMLAB_THERMOGRAPHY_SOURCES
  src/convert.cpp
  src/experiment_frames.cpp
  src/flow.cpp
  src/fff.cpp
  src/import.cpp
  src/iso18434.cpp
  src/jpeg_segments.cpp
  src/metadata.cpp
  src/multi_frame_file.cpp
  src/png16.cpp
  src/radiometry.cpp
  src/recording.cpp
  src/roi.cpp
  src/single_frame_file.cpp
  src/synth.cpp
  src/synth_files.cpp
  src/tiff_ifd.cpp
  src/tlinear_image.cpp
  src/writers.cpp
  src/formats/format_table.cpp)
foreach(format ${DRUMLAB_THERMOGRAPHY_FORMATS})
  list(APPEND DRUMLAB_THERMOGRAPHY_SOURCES src/formats/${format}.cpp)
endforeach()
drumlab_add_library(thermography SOURCES ${DRUMLAB_THERMOGRAPHY_SOURCES}
  PUBLIC_LIBS drumlab::core
  PRIVATE_LIBS drumlab::h5 OpenMP::OpenMP_CXX opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::CHARLS PkgConfig::LIBDEFLATE)
option(DRUMLAB_BUILD_FUZZ "Build the thermography libFuzzer targets (clang++)" OFF)
if(DRUMLAB_BUILD_FUZZ)
  # Coverage instrumentation for libFuzzer; ASan/UBSan come from DRUMLAB_SANITIZE=ON.
  target_compile_options(drumlab_thermography PRIVATE -fsanitize=fuzzer-no-link)
endif()
