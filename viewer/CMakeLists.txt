# combmap::viewer — pictures of a map (docs/method.md §4.8): the spatial, semantic and debug views,
# the scan mosaic and the RViz marker arrays. The viewer plugin's sinks (viewer.pictures,
# viewer.rviz, viewer.review) and `combmap render` use it; it links no plugin.
file(GLOB combmap_viewer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_viewer SHARED ${combmap_viewer_sources})
add_library(combmap::viewer ALIAS combmap_viewer)
target_include_directories(combmap_viewer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_viewer PUBLIC combmap::framework opencv_imgproc opencv_imgcodecs
                      PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
