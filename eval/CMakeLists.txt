# combmap_eval: the metrics every eval tool and eval stage computes (docs/metrics.md).
file(GLOB combmap_eval_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_eval SHARED ${combmap_eval_sources})
add_library(combmap::eval ALIAS combmap_eval)
target_include_directories(combmap_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_eval PUBLIC combmap::framework opencv_core PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
target_link_libraries(combmap_eval PRIVATE opencv_imgproc opencv_imgcodecs  # plot.cpp
  combmap::registration  # map metrics: the registration's k-d tree over the true cells
  combmap::imaging)  # real_crops.cpp: the classifier's cell crop
if(COMBMAP_BUILD_TESTS)
  # real_images_test and real_crops_test write images
  combmap_add_library_tests(combmap::eval PREFIX eval LINK opencv_imgproc opencv_imgcodecs combmap::imaging combmap::testkit
    combmap::sim)  # image_statistics_test renders tiles with known settings
endif()
if(COMBMAP_BUILD_TESTS)
  # coco_eval_test.cpp checks COCO mode against coco_reference.py run by Debian's python (numpy).
  target_compile_definitions(combmap_test_eval PRIVATE COMBMAP_PYTHON="/usr/bin/python3"
                             COMBMAP_EVAL_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests"
                             COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
