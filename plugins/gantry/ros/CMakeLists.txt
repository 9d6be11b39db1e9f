# ROS 1 bags and live topics for the gantry plugin, C++17 (cmake/CombmapRos.cmake). Only
# bag_io.hpp and topic_io.hpp, which have no ROS type in them, are seen by the plugin's C++20 code.
combmap_add_ros_library(combmap_gantry_ros SOURCES bag_io.cpp image_conversion.cpp topic_io.cpp
                        LIBRARIES opencv_core combmap_ros_bag combmap_ros_node
                        combmap_framework)
# The plugin's rosbag_unavailable.cpp stands in for bag_io.cpp when this library is absent.
target_compile_definitions(combmap_gantry_ros PUBLIC COMBMAP_GANTRY_HAVE_ROS=1)
