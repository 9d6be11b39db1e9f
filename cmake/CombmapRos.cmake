# ROS 1 from Debian, without catkin: the message packages through pkg-config, the libraries with
# find_library (find_package(rosbag_storage) pulls in ROS 2's ament and fails at configure time).
# ROS message headers do not compile as C++20, so everything that includes them lives in
# targets made by combmap_add_ros_library(), compiled as C++17, with no ROS type in a public
# header. COMBMAP_HAVE_ROS tells whether the packages were found.
find_package(PkgConfig QUIET)
set(COMBMAP_HAVE_ROS OFF)
if(PkgConfig_FOUND)
  pkg_check_modules(ROS1MSG QUIET IMPORTED_TARGET roscpp_serialization std_msgs geometry_msgs
                    sensor_msgs visualization_msgs console_bridge)
  find_library(ROSBAG_STORAGE_LIBRARY rosbag_storage)
  find_library(CV_BRIDGE_LIBRARY cv_bridge)
  find_library(ROSTIME_LIBRARY rostime)
  find_library(CPP_COMMON_LIBRARY cpp_common)
  find_library(ROSCPP_LIBRARY roscpp)
  find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h)
  # A live node (subscribing to a camera, publishing markers): roscpp and its XML-RPC client.
  pkg_check_modules(ROS1NODE QUIET IMPORTED_TARGET roscpp xmlrpcpp)
  if(ROS1MSG_FOUND AND ROS1NODE_FOUND AND ROSBAG_STORAGE_LIBRARY AND CV_BRIDGE_LIBRARY AND ROSBAG_INCLUDE_DIR)
    set(COMBMAP_HAVE_ROS ON)
  endif()
endif()
message(STATUS "combmap: ROS 1 bag support ${COMBMAP_HAVE_ROS}")

# combmap_add_ros_library(<target> SOURCES ... [LIBRARIES ...]) — a static C++17 library.
function(combmap_add_ros_library target)
  cmake_parse_arguments(R "" "" "SOURCES;LIBRARIES" ${ARGN})
  add_library(${target} STATIC ${R_SOURCES})
  set_target_properties(${target} PROPERTIES CXX_STANDARD 17 CXX_VISIBILITY_PRESET hidden)
  target_include_directories(${target} SYSTEM PRIVATE ${ROSBAG_INCLUDE_DIR}
    /usr/include/pluginlib /usr/include/class_loader /usr/include/ament_index_cpp
    /usr/include/rcpputils /usr/include/rcutils)
  target_link_libraries(${target} PUBLIC ${R_LIBRARIES} PRIVATE PkgConfig::ROS1MSG ${ROSBAG_STORAGE_LIBRARY}
    ${CV_BRIDGE_LIBRARY} ${ROSTIME_LIBRARY} ${CPP_COMMON_LIBRARY} opencv_core opencv_imgproc opencv_imgcodecs)
endfunction()
