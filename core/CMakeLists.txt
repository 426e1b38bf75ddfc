set(DRUMLAB_GIT_SOURCE ${CMAKE_CURRENT_BINARY_DIR}/git_describe.cpp)
add_custom_target(drumlab_git_describe
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${DRUMLAB_GIT_SOURCE}
          -P ${PROJECT_SOURCE_DIR}/cmake/GitDescribe.cmake
  BYPRODUCTS ${DRUMLAB_GIT_SOURCE}
  COMMENT "git describe for the run metadata")

drumlab_add_library(core
  SOURCES src/blocking.cpp src/config.cpp src/curves.cpp src/files.cpp src/folder_lock.cpp src/progress.cpp src/record.cpp src/run_info.cpp src/text.cpp
          ${DRUMLAB_GIT_SOURCE}
  PUBLIC_LIBS nlohmann_json::nlohmann_json
  PRIVATE_LIBS tomlplusplus::tomlplusplus fmt::fmt)
target_compile_definitions(drumlab_core PRIVATE
  DRUMLAB_VERSION="${PROJECT_VERSION}"
  DRUMLAB_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
add_dependencies(drumlab_core drumlab_git_describe)
