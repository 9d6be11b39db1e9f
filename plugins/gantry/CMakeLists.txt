# The gantry plugin: one stage per file (glob), plus ROS 1 bag code in ros/ built as C++17.
file(GLOB gantry_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB gantry_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(REMOVE_ITEM gantry_sources ${gantry_tests})
# A roscore and rosbag play: its own executable, since roscpp allows one master per process.
list(REMOVE_ITEM gantry_tests ${CMAKE_CURRENT_SOURCE_DIR}/ros_live_test.cpp)
set(gantry_libraries combmap::sim combmap::imaging combmap::recording opencv_imgproc opencv_imgcodecs opencv_videoio opencv_calib3d)
if(COMBMAP_HAVE_ROS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ros/CMakeLists.txt)
  add_subdirectory(ros)
  list(APPEND gantry_libraries combmap_gantry_ros)
endif()
combmap_add_plugin(gantry SOURCES ${gantry_sources} LIBRARIES ${gantry_libraries} TESTS ${gantry_tests})
if(COMBMAP_BUILD_TESTS AND TARGET combmap_gantry_ros)
  add_executable(combmap_test_gantry_ros_live ros_live_test.cpp)
  target_link_libraries(combmap_test_gantry_ros_live PRIVATE combmap_gantry_objects combmap::testkit)
  add_dependencies(combmap_test_gantry_ros_live combmap_plugin_gantry)
  target_compile_definitions(combmap_test_gantry_ros_live PRIVATE COMBMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  combmap_discover_tests(combmap_test_gantry_ros_live PREFIX plugin.gantry.ros_live LABELS plugin
                         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} TIMEOUT 300
                         ENVIRONMENT "COMBMAP_PLUGIN_PATH=" "COMBMAP_CLI=$<TARGET_FILE:combmap>")
endif()
