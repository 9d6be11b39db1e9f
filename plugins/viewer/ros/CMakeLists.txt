# RViz markers through ROS 1 (bags and a live roscpp node), C++17 (cmake/CombmapRos.cmake). Only
# marker_io.hpp, which has no ROS type in it, is seen by the plugin's C++20 code.
pkg_check_modules(VIEWER_ROS QUIET IMPORTED_TARGET roscpp tf2_msgs xmlrpcpp)
if(NOT VIEWER_ROS_FOUND)
  message(STATUS "combmap viewer: roscpp/tf2_msgs/xmlrpcpp not found; viewer.rviz cannot write markers")
  return()
endif()
combmap_add_ros_library(combmap_viewer_ros SOURCES marker_io.cpp LIBRARIES PkgConfig::VIEWER_ROS combmap_ros_bag combmap_ros_node)
target_include_directories(combmap_viewer_ros PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/viewer/include)
# The plugin's ros_unavailable.cpp stands in for marker_io.cpp when this library is absent.
target_compile_definitions(combmap_viewer_ros PUBLIC COMBMAP_VIEWER_HAVE_ROS=1)
