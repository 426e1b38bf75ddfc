# The report tests parse the page with pugixml (Debian libpugixml-dev) and look at PNGs with
# OpenCV; headless Chromium and xmllint are used when installed and skipped otherwise.
drumlab_add_test(reports_metrics_test SOURCES metrics_test.cpp LIBS drumlab::reports drumlab::core)
find_package(pugixml QUIET)
if(pugixml_FOUND)
  drumlab_add_test(reports_report_test SOURCES report_test.cpp
                   LIBS drumlab::reports drumlab::h5 drumlab::core fmt::fmt pugixml::pugixml
                        opencv_core opencv_imgcodecs)
else()
  message(WARNING "drumlab: pugixml not found (Debian package 'libpugixml-dev'); reports_report_test is not built")
endif()
