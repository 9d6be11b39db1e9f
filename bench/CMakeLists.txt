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
add_library(combmap_bench_map_pipeline STATIC map_bench_pipeline.cpp)
target_link_libraries(combmap_bench_map_pipeline PUBLIC combmap::framework PRIVATE combmap::recording fmt::fmt)
add_executable(combmap_bench_map map_bench.cpp)
target_link_libraries(combmap_bench_map PRIVATE combmap_bench_map_pipeline CLI11::CLI11)
target_compile_definitions(combmap_bench_map PRIVATE COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Its record and replay pipelines: a recorded PNG scan replayed gives the simulated run's maps.
if(COMBMAP_BUILD_TESTS)
  add_executable(combmap_test_bench_map map_bench_pipeline_test.cpp ${CMAKE_SOURCE_DIR}/tests/framework/main_test.cpp)
  target_link_libraries(combmap_test_bench_map PRIVATE combmap_bench_map_pipeline combmap::recording combmap::testkit doctest::doctest)
  target_compile_definitions(combmap_test_bench_map PRIVATE COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  combmap_depends_on_plugins(combmap_test_bench_map)
  combmap_discover_tests(combmap_test_bench_map PREFIX bench.map ENVIRONMENT "COMBMAP_PLUGIN_PATH=")
endif()
# The temporal filter's batch prediction: 10,000 cells by one day (target < 1 ms).
add_executable(combmap_bench_filter filter_bench.cpp)
target_link_libraries(combmap_bench_filter PRIVATE combmap::filter fmt::fmt)
