drumlab_add_library(core
  SOURCES src/config.cpp src/curves.cpp src/files.cpp src/progress.cpp src/run_info.cpp
  PUBLIC_LIBS nlohmann_json::nlohmann_json
  PRIVATE_LIBS tomlplusplus::tomlplusplus fmt::fmt)
target_compile_definitions(drumlab_core PRIVATE
  DRUMLAB_VERSION="${PROJECT_VERSION}"
  DRUMLAB_GIT_DESCRIBE="${DRUMLAB_GIT_DESCRIBE}"
  DRUMLAB_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
