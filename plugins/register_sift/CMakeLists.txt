combmap_add_plugin(register_sift
  SOURCES sift_scan.cpp plugin.cpp
  LIBRARIES combmap::registration
  TESTS sift_scan_test.cpp
  TEST_LIBRARIES combmap::registration_testing)
