combmap_add_plugin(classify
  SOURCES xresnet_stage.cpp truth_stage.cpp central_window.cpp crop_memory.cpp plugin.cpp
  LIBRARIES combmap::classifier combmap::imaging fmt::fmt
  TESTS classify_test.cpp truth_stage_test.cpp
  TEST_LIBRARIES combmap::sim combmap::imaging)
if(TARGET combmap_test_plugin_classify)
  target_compile_definitions(combmap_test_plugin_classify PRIVATE
                             COMBMAP_CLASSIFY_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata"
                             COMBMAP_CLASSIFY_MODEL="${CMAKE_SOURCE_DIR}/models/cell_classifier.onnx")
endif()

if(COMBMAP_BUILD_BENCH)
  add_executable(combmap_bench_classify bench_classify.cpp)
  target_link_libraries(combmap_bench_classify PRIVATE combmap::classifier combmap::sim fmt::fmt)
  target_compile_definitions(combmap_bench_classify PRIVATE
                             COMBMAP_CLASSIFY_MODEL="${CMAKE_SOURCE_DIR}/models/cell_classifier.onnx"
                             COMBMAP_CLASSIFY_TORCH_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/bench_torch.py")
endif()

# One training iteration on a tiny simulated dataset, export, OpenCV DNN check and the confusion
# matrix read back by the filter (training/classifier/smoke_test.sh); skipped without torch.
if(COMBMAP_BUILD_TESTS)
  combmap_add_script_test(training.classifier_smoke LABELS training slow
    COMMAND ${CMAKE_SOURCE_DIR}/training/classifier/smoke_test.sh $<TARGET_FILE:combmap> ${CMAKE_CURRENT_BINARY_DIR}/smoke)
endif()
