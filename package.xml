<?xml version="1.0"?>
<!-- combmap as a ROS 1 package, for roslaunch and rospack (docs/ros-live.md): no catkin; the CLI
     is built with CMake (README) or installed from the Debian package. Put this folder (the
     source tree) or <prefix>/share/combmap (installed) on ROS_PACKAGE_PATH. -->
<package format="3">
  <name>combmap</name>
  <version>0.1.0</version>
  <description>Semantic maps of honeybee combs from gantry camera scans: live from ROS camera and pose topics, markers for RViz.</description>
  <maintainer email="combmap@localhost">combmap developers</maintainer>
  <license>MIT</license>
  <buildtool_depend>cmake</buildtool_depend>
  <depend>roscpp</depend>
  <depend>rosbag_storage</depend>
  <depend>cv_bridge</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>tf2_msgs</depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <export>
    <build_type>cmake</build_type>
  </export>
</package>
