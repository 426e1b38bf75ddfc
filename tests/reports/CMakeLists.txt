# The report tests parse the page with pugixml (Debian libpugixml-dev) and look at PNGs with
# OpenCV; headless Chromium and xmllint are used when installed and skipped otherwise.
drumlab_add_test(reports_metrics_test SOURCES metrics_test.cpp LIBS drumlab::reports drumlab::core)
find_package(pugixml QUIET)
if(pugixml_FOUND)
  drumlab_add_test(reports_report_test SOURCES report_test.cpp
                   LIBS drumlab::reports drumlab::h5 drumlab::core fmt::fmt pugixml::pugixml
                        opencv_core opencv_imgcodecs)
  # The calibration on an emulator (calibration/emulator.json and the rounds' logs).
  drumlab_add_test(reports_emulator_test SOURCES emulator_report_test.cpp
                   LIBS drumlab::reports drumlab::h5 drumlab::core fmt::fmt pugixml::pugixml)
else()
  message(WARNING "drumlab: pugixml not found (Debian package 'libpugixml-dev'); reports_report_test is not built")
endif()
# The evaluation log's one reader, in the calibration's resume and the report (the stand-in drum).
drumlab_add_test(reports_evaluation_log_test SOURCES evaluation_log_test.cpp
                 LIBS drumlab::reports drumlab::calibration drumlab::core)
target_include_directories(reports_evaluation_log_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
