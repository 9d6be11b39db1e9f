# Benchmarks: programs that print figures (never timed tests).
if(COMBMAP_BUILD_TESTS)
  add_executable(combmap_bench_runtime runtime_bench.cpp)
  target_link_libraries(combmap_bench_runtime PRIVATE combmap::testkit)
  add_dependencies(combmap_bench_runtime combmap_plugin_testing)
endif()
# It times the detectors' code directly (their objects): built only when both plugins are.
if(TARGET combmap_detect_cht_objects AND TARGET combmap_detect_yolo_objects)
  add_executable(combmap_bench_detectors detector_bench.cpp)
  target_link_libraries(combmap_bench_detectors PRIVATE combmap_detect_cht_objects combmap_detect_yolo_objects opencv_imgcodecs
                        combmap::sim fmt::fmt)
  # the PyTorch timing scripts it spawns live in the source tree
  target_compile_definitions(combmap_bench_detectors PRIVATE COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
add_executable(combmap_bench_map map_bench.cpp)
target_link_libraries(combmap_bench_map PRIVATE combmap::framework fmt::fmt CLI11::CLI11)
target_compile_definitions(combmap_bench_map PRIVATE COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The temporal filter's batch prediction: 10,000 cells by one day (target < 1 ms).
add_executable(combmap_bench_filter filter_bench.cpp)
target_link_libraries(combmap_bench_filter PRIVATE combmap::filter fmt::fmt)
