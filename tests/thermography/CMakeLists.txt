# One executable per test file, named ThermographyTest_<name> for <name>_test.cpp.
set(DRUMLAB_THERMOGRAPHY_TESTS
  exiftool
  experiment_frames
  flow
  formats
  import
  png16
  radiometry
  real_files
  robustness
  synth_roundtrip
)
foreach(short ${DRUMLAB_THERMOGRAPHY_TESTS})
  drumlab_add_test(ThermographyTest_${short} SOURCES ${short}_test.cpp
    LIBS drumlab::thermography drumlab::core drumlab::h5)
  target_include_directories(ThermographyTest_${short} PRIVATE ${PROJECT_SOURCE_DIR}/thermography/src)
endforeach()
# The PNG reader is checked against libpng (through OpenCV); its test writes PNGs with libdeflate.
target_link_libraries(ThermographyTest_png16 PRIVATE opencv_core opencv_imgcodecs PkgConfig::LIBDEFLATE)
if(DRUMLAB_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
# The format table test compares the table with the CMake list of format files and fuzz targets.
include(${PROJECT_SOURCE_DIR}/thermography/formats.cmake)
string(REPLACE ";" "," drumlab_formats_csv "${DRUMLAB_THERMOGRAPHY_FORMATS}")
target_compile_definitions(ThermographyTest_formats PRIVATE DRUMLAB_THERMOGRAPHY_FORMATS="${drumlab_formats_csv}")
