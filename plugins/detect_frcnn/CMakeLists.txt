combmap_add_plugin(detect_frcnn
  SOURCES frcnn_model.cpp frcnn_detector.cpp plugin.cpp
  LIBRARIES combmap::detection opencv_dnn opencv_imgproc yaml-cpp fmt::fmt
  TESTS frcnn_test.cpp
  TEST_LIBRARIES nlohmann_json::nlohmann_json opencv_imgcodecs combmap::sim)

# One training iteration on a tiny exported dataset (training/frcnn/train.py), then export.py;
# skipped (exit 77) where Debian's python3 lacks torch.
if(COMBMAP_BUILD_TESTS)
  combmap_add_script_test(training.frcnn_smoke LABELS training slow
    COMMAND ${CMAKE_SOURCE_DIR}/training/frcnn/smoke_test.sh $<TARGET_FILE:combmap> ${CMAKE_CURRENT_BINARY_DIR}/smoke)
endif()

if(COMBMAP_BUILD_BENCH)
  add_executable(combmap_bench_frcnn bench_frcnn.cpp)
  target_link_libraries(combmap_bench_frcnn PRIVATE combmap_detect_frcnn_objects combmap::sim opencv_imgcodecs fmt::fmt)
  target_compile_definitions(combmap_bench_frcnn PRIVATE COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
