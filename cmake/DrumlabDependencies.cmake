# Finds every dependency with find_package; a missing one stops the configure step with the name of
# the Debian package that provides it (scripts/install-deps installs them all).
macro(drumlab_require package debian)
  find_package(${package} ${ARGN} QUIET)
  if(NOT ${package}_FOUND)
    message(FATAL_ERROR "drumlab: dependency '${package}' not found. Install the Debian package "
                        "'${debian}' (or run scripts/install-deps).")
  endif()
endmacro()

drumlab_require(Eigen3 libeigen3-dev 3.4 NO_MODULE)
drumlab_require(OpenMP libomp-dev COMPONENTS CXX)
drumlab_require(OpenCV libopencv-dev 4.6 COMPONENTS core imgproc imgcodecs)
drumlab_require(NLopt libnlopt-dev 2.7 CONFIG)
drumlab_require(HDF5 libhdf5-dev COMPONENTS C HL)
drumlab_require(GTest "libgtest-dev libgmock-dev")
drumlab_require(CLI11 libcli11-dev CONFIG)
drumlab_require(tomlplusplus libtomlplusplus-dev CONFIG)
drumlab_require(fmt libfmt-dev CONFIG)
drumlab_require(spdlog libspdlog-dev CONFIG)
drumlab_require(nlohmann_json nlohmann-json3-dev 3.10 CONFIG)
drumlab_require(Threads libc6-dev)

# CharLS ships no CMake package on Debian 12: pkg-config finds it.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(CHARLS QUIET IMPORTED_TARGET charls)
endif()
if(NOT CHARLS_FOUND)
  find_path(CHARLS_INCLUDE_DIR charls/charls.h)
  find_library(CHARLS_LIBRARY charls)
  if(NOT CHARLS_INCLUDE_DIR OR NOT CHARLS_LIBRARY)
    message(FATAL_ERROR "drumlab: dependency 'CharLS' not found. Install the Debian package "
                        "'libcharls-dev' (or run scripts/install-deps).")
  endif()
  add_library(PkgConfig::CHARLS UNKNOWN IMPORTED)
  set_target_properties(PkgConfig::CHARLS PROPERTIES IMPORTED_LOCATION ${CHARLS_LIBRARY}
                                                     INTERFACE_INCLUDE_DIRECTORIES ${CHARLS_INCLUDE_DIR})
endif()

# libdeflate (PNG inflate in the thermography readers) ships no CMake package on Debian 12 either.
if(PkgConfig_FOUND)
  pkg_check_modules(LIBDEFLATE QUIET IMPORTED_TARGET libdeflate)
endif()
if(NOT LIBDEFLATE_FOUND)
  find_path(LIBDEFLATE_INCLUDE_DIR libdeflate.h)
  find_library(LIBDEFLATE_LIBRARY deflate)
  if(NOT LIBDEFLATE_INCLUDE_DIR OR NOT LIBDEFLATE_LIBRARY)
    message(FATAL_ERROR "drumlab: dependency 'libdeflate' not found. Install the Debian package "
                        "'libdeflate-dev' (or run scripts/install-deps).")
  endif()
  add_library(PkgConfig::LIBDEFLATE UNKNOWN IMPORTED)
  set_target_properties(PkgConfig::LIBDEFLATE PROPERTIES IMPORTED_LOCATION ${LIBDEFLATE_LIBRARY}
                                                         INTERFACE_INCLUDE_DIRECTORIES ${LIBDEFLATE_INCLUDE_DIR})
endif()

find_program(GNUPLOT_EXECUTABLE gnuplot)
if(NOT GNUPLOT_EXECUTABLE)
  message(WARNING "drumlab: gnuplot not found (Debian package 'gnuplot-nox'); `drumlab report` "
                  "will write figure data and scripts but no images.")
endif()
