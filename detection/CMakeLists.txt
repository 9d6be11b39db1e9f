# combmap::detection — what every learned cell detector does around its network: resample a tile
# to the model's working scale, cut it into overlapping windows, map each window's cells back to
# tile pixels and merge them (docs/detectors.md). detect_yolo and detect_frcnn link it.
file(GLOB combmap_detection_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_detection SHARED ${combmap_detection_sources})
add_library(combmap::detection ALIAS combmap_detection)
target_include_directories(combmap_detection PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_detection PUBLIC combmap::framework opencv_core PRIVATE opencv_imgproc fmt::fmt)
if(COMBMAP_BUILD_TESTS)
  combmap_add_library_tests(combmap::detection PREFIX detection LINK opencv_imgproc)
endif()
