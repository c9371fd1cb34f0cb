<?xml version="1.0"?>
<!-- seqloc_node on a camera topic (ros/node/seqloc_node.cpp documents its parameters).
     The build makes build/ros a ROS package named seqloc holding the node, so:
       ROS_PACKAGE_PATH=$PWD/build/ros:$ROS_PACKAGE_PATH roslaunch ros/launch/seqloc_node.launch \
           map:=$PWD/maps/line image:=/camera/image_raw
     Paths are given absolute: roslaunch starts the node in ROS_HOME, not here. -->
<launch>
  <arg name="map" doc="map directory (seqloc build-map), absolute"/>
  <arg name="config" default="" doc="localizer YAML, absolute (empty: the built-in defaults)"/>
  <arg name="image" default="/camera/image_raw" doc="the camera's image topic"/>
  <arg name="compressed" default="false" doc="subscribe IMAGE/compressed (sensor_msgs/CompressedImage)"/>
  <arg name="queue_size" default="1" doc="images waiting for the Localizer (the oldest is dropped)"/>
  <arg name="frame_id" default="map" doc="frame_id of ~match and ~pose"/>
  <arg name="out" default="" doc="the answers as seqloc localize --out writes them (empty: none)"/>
  <arg name="node_name" default="seqloc_node"/>

  <node pkg="seqloc" type="seqloc_node" name="$(arg node_name)" output="screen" required="true">
    <param name="map" value="$(arg map)"/>
    <param name="config" value="$(arg config)"/>
    <param name="compressed" value="$(arg compressed)"/>
    <param name="queue_size" value="$(arg queue_size)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="out" value="$(arg out)"/>
    <remap from="image" to="$(arg image)"/>
  </node>
</launch>
