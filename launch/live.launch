<!-- The live pipeline and RViz together (docs/ros-live.md):
       ROS_PACKAGE_PATH=$PWD:/usr/share roslaunch combmap live.launch
     combmap subscribes to the camera and pose topics (pipelines/ros_live.yaml, gantry.ros_live),
     maps the comb and publishes the map's markers on /combmap/markers, which RViz shows with
     config/combmap.rviz. Arguments: the topics, the output folder, rviz:=false for no RViz. -->
<launch>
  <arg name="image_topic" default="/hive_2/xy_0/camera/image_mono/compressed"/>
  <arg name="position_topic" default="/hive_2/xy_0/xy_position"/>
  <arg name="scan_start_topic" default="/combmap/scan_start"/>
  <arg name="scale_mm_per_px" default="0.033"/>
  <arg name="pipeline" default="$(find combmap)/pipelines/ros_live.yaml"/>
  <arg name="out" default="$(env HOME)/combmap-live"/>
  <arg name="rviz" default="true"/>
  <node name="combmap" pkg="combmap" type="combmap_node" output="screen" required="true"
        args="run $(arg pipeline) --out $(arg out)
              --set gantry.image_topic=$(arg image_topic) --set gantry.position_topic=$(arg position_topic)
              --set gantry.scan_start_topic=$(arg scan_start_topic) --set gantry.scale_mm_per_px=$(arg scale_mm_per_px)"/>
  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-d $(find combmap)/config/combmap.rviz"/>
</launch>
