# What the plugins' ROS 1 libraries share (C++17, cmake/CombmapRos.cmake).
combmap_add_ros_library(combmap_ros_bag SOURCES bag_writing.cpp)
target_include_directories(combmap_ros_bag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../include)
# This process's ROS node, which the viewer (markers) and the gantry (camera topics) share.
combmap_add_ros_library(combmap_ros_node SOURCES ros_node.cpp LIBRARIES PkgConfig::ROS1NODE)
target_include_directories(combmap_ros_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
