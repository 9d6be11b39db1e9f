# combmap::classifier — the cell content classifier without a pipeline (docs/method.md §4.6): the
# ONNX net through OpenCV DNN, its sidecar, the crops it takes. The classify plugin's stage,
# `combmap eval classification` and the classifier benchmark use it; it links no plugin.
file(GLOB combmap_classifier_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_classifier SHARED ${combmap_classifier_sources})
add_library(combmap::classifier ALIAS combmap_classifier)
target_include_directories(combmap_classifier PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_classifier PUBLIC combmap::framework opencv_dnn
                      PRIVATE combmap::imaging opencv_imgproc fmt::fmt yaml-cpp)
