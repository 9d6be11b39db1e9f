# combmap::detection — what every learned cell detector does around its network: resample a tile
# to the model's working scale, cut it into overlapping windows, map each window's cells back to
# tile pixels and merge them (docs/detectors.md). detect_yolo and detect_frcnn link it.
file(GLOB combmap_detection_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_detection SHARED ${combmap_detection_sources})
add_library(combmap::detection ALIAS combmap_detection)
target_include_directories(combmap_detection PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_detection PUBLIC combmap::framework opencv_core PRIVATE opencv_imgproc fmt::fmt)
if(COMBMAP_BUILD_TESTS)
  file(GLOB combmap_detection_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp)
  add_executable(combmap_test_detection ${combmap_detection_tests} ${CMAKE_SOURCE_DIR}/tests/framework/main_test.cpp)
  target_link_libraries(combmap_test_detection PRIVATE combmap::detection doctest::doctest opencv_imgproc)
  combmap_discover_tests(combmap_test_detection PREFIX detection)
endif()
