add_library(combmap_framework SHARED
  src/byte_io.cpp
  src/image_file.cpp
  src/csv.cpp
  src/diagnostics.cpp
  src/install_paths.cpp
  src/map_io.cpp
  src/metrics.cpp
  src/model_path.cpp
  src/options.cpp
  src/options_yaml.cpp
  src/pipeline.cpp
  src/registry.cpp
  src/resume.cpp
  src/runtime.cpp
  src/run_profile.cpp
  src/scan_journal.cpp
  src/season_time.cpp
  src/single_stage.cpp
  src/stage.cpp
  src/tile_bounds.cpp
  src/vocabulary.cpp)
add_library(combmap::framework ALIAS combmap_framework)
target_include_directories(combmap_framework PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(combmap_framework
  PUBLIC Eigen3::Eigen opencv_core yaml-cpp fmt::fmt Boost::headers Boost::filesystem ${CMAKE_DL_LIBS}
  PRIVATE TBB::tbb nlohmann_json::nlohmann_json ZLIB::ZLIB JPEG::JPEG opencv_imgcodecs)
# Plugins and models are found relative to this library (install_paths.hpp): the build tree has
# the installed layout, its models a link to the source's.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/combmap)
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/models ${CMAKE_BINARY_DIR}/share/combmap/models SYMBOLIC)

if(COMBMAP_HAVE_ROS)
  add_subdirectory(ros)
endif()
if(COMBMAP_BUILD_TESTS)
  add_subdirectory(testkit)
endif()
