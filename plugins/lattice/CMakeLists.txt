combmap_add_plugin(lattice
  SOURCES lattice_completion.cpp plugin.cpp
  LIBRARIES combmap::registration opencv_imgproc fmt::fmt
  TESTS lattice_completion_test.cpp
  TEST_LIBRARIES combmap::sim opencv_imgcodecs)
