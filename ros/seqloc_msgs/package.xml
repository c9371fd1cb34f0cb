<?xml version="1.0"?>
<package format="2">
  <name>seqloc_msgs</name>
  <version>0.1.0</version>
  <description>Messages of seqloc_node (seqloc's online place recognition answers).</description>
  <maintainer email="seqloc@localhost">seqloc</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
