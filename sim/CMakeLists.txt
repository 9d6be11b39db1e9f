# combmap_sim: the hive simulator (comb lattice, colony biology, gantry scans, IR tile rendering).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)

add_library(combmap_sim SHARED
  src/options.cpp
  src/comb.cpp
  src/biology.cpp
  src/gantry.cpp
  src/render.cpp
  src/simulator.cpp
  src/surface.cpp
  src/datasets_options.cpp
  src/datasets.cpp
  src/dataset_detection.cpp
  src/dataset_crops.cpp
  src/dataset_tile_pairs.cpp
  src/dataset_map_pairs.cpp)
add_library(combmap::sim ALIAS combmap_sim)
target_include_directories(combmap_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(combmap_sim PUBLIC cxx_std_20)
target_link_libraries(combmap_sim
  PUBLIC combmap::framework opencv_core Eigen3::Eigen
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d fmt::fmt nlohmann_json::nlohmann_json
  combmap::imaging TBB::tbb  # the dataset export: the cell crop, parallel rendering and writing
  combmap::eval)  # a real comb face (surface_image): its marks, read as `combmap eval real` reads them

if(COMBMAP_BUILD_TESTS)
  find_package(doctest REQUIRED)
  file(GLOB combmap_sim_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp)
  add_executable(combmap_test_sim ${combmap_sim_test_sources})
  target_link_libraries(combmap_test_sim PRIVATE combmap::sim doctest::doctest opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
  combmap_discover_tests(combmap_test_sim PREFIX sim)
endif()

if(COMBMAP_BUILD_BENCH)
  add_executable(combmap_bench_render bench/render_bench.cpp)
  target_link_libraries(combmap_bench_render PRIVATE combmap::sim opencv_imgcodecs CLI11::CLI11)
  # Wall time of the small all-datasets export datasets_test checks.
  add_executable(combmap_bench_export bench/export_bench.cpp)
  target_link_libraries(combmap_bench_export PRIVATE combmap::sim fmt::fmt CLI11::CLI11)
  # Cells bees hide per tile with one frame and with a burst per stop: docs/simulator.md.
  add_executable(combmap_bench_burst bench/burst_bench.cpp)
  target_link_libraries(combmap_bench_burst PRIVATE combmap::sim combmap::imaging opencv_imgproc fmt::fmt CLI11::CLI11)
  # Renders a tile next to a downscaled real tile: docs/simulator-vs-real.png.
  add_executable(combmap_sim_compare bench/compare_figure.cpp)
  target_link_libraries(combmap_sim_compare PRIVATE combmap::sim opencv_imgproc opencv_imgcodecs)
endif()
