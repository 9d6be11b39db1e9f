combmap_add_plugin(detect_yolo
  SOURCES yolo_detector.cpp plugin.cpp
  LIBRARIES combmap::detection opencv_dnn opencv_imgproc
  TESTS yolo_detector_test.cpp
  TEST_LIBRARIES combmap::sim)

if(TARGET combmap_test_plugin_detect_yolo)
  target_compile_definitions(combmap_test_plugin_detect_yolo PRIVATE
                             COMBMAP_DETECT_YOLO_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata")
endif()

# One training iteration on a tiny simulated dataset, export and the OpenCV DNN check
# (training/yolo/smoke_test.sh); skipped with a message where Debian's python3 lacks torch.
if(COMBMAP_BUILD_TESTS)
  combmap_add_script_test(training.yolo_smoke LABELS training slow
    COMMAND ${CMAKE_SOURCE_DIR}/training/yolo/smoke_test.sh $<TARGET_FILE:combmap> ${CMAKE_CURRENT_BINARY_DIR}/smoke)
endif()
