# Also builds on its own against an installed combmap (docs/install.md):
#   cmake -S plugins/example -B build-example -DCMAKE_PREFIX_PATH=/usr && cmake --build build-example
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(combmap_example_plugin LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  find_package(combmap 0.1 REQUIRED)
endif()
combmap_add_plugin(example
  SOURCES synthetic_tiles.cpp dark_spots.cpp count_csv.cpp plugin.cpp
  LIBRARIES opencv_imgproc
  TESTS example_test.cpp)
