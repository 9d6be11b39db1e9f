combmap_add_plugin(example
  SOURCES synthetic_tiles.cpp dark_spots.cpp count_csv.cpp plugin.cpp
  LIBRARIES opencv_imgproc
  TESTS example_test.cpp)
