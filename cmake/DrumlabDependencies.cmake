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
drumlab_require(GSL libgsl-dev 2.6)  # Sobol' designs, FFT (calibration)

# Libraries that ship no CMake package on Debian 12: pkg-config finds them, else a plain header and
# library search; either way the result is the imported target PkgConfig::<VAR>.
function(drumlab_require_library var name module header library debian)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(${var} QUIET IMPORTED_TARGET GLOBAL ${module})
  endif()
  if(NOT ${var}_FOUND)
    find_path(${var}_INCLUDE_DIR ${header})
    find_library(${var}_LIBRARY ${library})
    if(NOT ${var}_INCLUDE_DIR OR NOT ${var}_LIBRARY)
      message(FATAL_ERROR "drumlab: dependency '${name}' not found. Install the Debian package "
                          "'${debian}' (or run scripts/install-deps).")
    endif()
    add_library(PkgConfig::${var} UNKNOWN IMPORTED GLOBAL)
    set_target_properties(PkgConfig::${var} PROPERTIES IMPORTED_LOCATION ${${var}_LIBRARY}
                                                       INTERFACE_INCLUDE_DIRECTORIES ${${var}_INCLUDE_DIR})
  endif()
endfunction()

drumlab_require_library(CHARLS CharLS charls charls/charls.h charls libcharls-dev)  # CSQ frames (JPEG-LS)
drumlab_require_library(LIBDEFLATE libdeflate libdeflate libdeflate.h deflate libdeflate-dev)  # PNG inflate

find_program(GNUPLOT_EXECUTABLE gnuplot)
if(NOT GNUPLOT_EXECUTABLE)
  message(WARNING "drumlab: gnuplot not found (Debian package 'gnuplot-nox'); `drumlab report` "
                  "will write figure data and scripts but no images.")
endif()
