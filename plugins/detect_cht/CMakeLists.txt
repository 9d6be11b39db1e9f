combmap_add_plugin(detect_cht
  SOURCES hough_detector.cpp plugin.cpp
  LIBRARIES opencv_imgproc
  TESTS hough_detector_test.cpp
  TEST_LIBRARIES combmap::sim)
