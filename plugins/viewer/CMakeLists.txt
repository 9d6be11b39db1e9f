# The viewer (docs/method.md §4.8): the sinks viewer.pictures, viewer.rviz and viewer.review over
# the picture library combmap::viewer (top-level viewer/, which `combmap render` also uses), and the
# ROS 1 marker code in ros/ (C++17).

set(viewer_libraries combmap::viewer combmap::review fmt::fmt)
if(COMBMAP_HAVE_ROS)
  add_subdirectory(ros)
endif()
if(TARGET combmap_viewer_ros)
  list(APPEND viewer_libraries combmap_viewer_ros)
endif()
combmap_add_plugin(viewer
  SOURCES pictures_sink.cpp rviz_sink.cpp review_sink.cpp ros_unavailable.cpp plugin.cpp
  LIBRARIES ${viewer_libraries}
  TESTS pictures_test.cpp rviz_test.cpp
  # The `combmap render` test runs the CLI (built in apps/, after the plugins).
  TEST_ENVIRONMENT "COMBMAP_CLI=$<TARGET_FILE:combmap>")
if(COMBMAP_BUILD_TESTS)
  # roscore, Xvfb and RViz: its own executable, since roscpp allows one master per process.
  add_executable(combmap_test_viewer_rviz rviz_live_test.cpp)
  target_link_libraries(combmap_test_viewer_rviz PRIVATE combmap_viewer_objects combmap::testkit)
  add_dependencies(combmap_test_viewer_rviz combmap_plugin_viewer)
  target_compile_definitions(combmap_test_viewer_rviz PRIVATE COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  combmap_discover_tests(combmap_test_viewer_rviz PREFIX plugin.viewer.rviz LABELS plugin WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                         ENVIRONMENT "COMBMAP_PLUGIN_PATH=" TIMEOUT 120)
endif()
if(COMBMAP_BUILD_BENCH)
  add_executable(combmap_bench_viewer bench_render_map.cpp)
  target_link_libraries(combmap_bench_viewer PRIVATE combmap::viewer fmt::fmt)
endif()
