add_library(combmap_framework SHARED
  src/byte_io.cpp
  src/csv.cpp
  src/diagnostics.cpp
  src/map_io.cpp
  src/metrics.cpp
  src/model_path.cpp
  src/options.cpp
  src/options_yaml.cpp
  src/pipeline.cpp
  src/registry.cpp
  src/runtime.cpp
  src/stage.cpp
  src/vocabulary.cpp)
add_library(combmap::framework ALIAS combmap_framework)
target_include_directories(combmap_framework PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_framework
  PUBLIC Eigen3::Eigen opencv_core yaml-cpp fmt::fmt Boost::headers Boost::filesystem ${CMAKE_DL_LIBS}
  PRIVATE TBB::tbb nlohmann_json::nlohmann_json ZLIB::ZLIB)
target_compile_definitions(combmap_framework PRIVATE COMBMAP_BUILD_PLUGIN_DIR="${COMBMAP_PLUGIN_OUTPUT_DIR}"
  COMBMAP_SOURCE_MODEL_DIR="${CMAKE_SOURCE_DIR}/models")

if(COMBMAP_HAVE_ROS)
  add_subdirectory(ros)
endif()
if(COMBMAP_BUILD_TESTS)
  add_subdirectory(testkit)
endif()
