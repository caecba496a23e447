<!-- Record one demonstration per ~start/~stop: btr_node in record mode.
     roslaunch btr_ros record.launch channels:=/path/to/channels.json record_path:=/tmp/run-{n}.csv -->
<launch>
  <arg name="channels" default="$(find btr_ros)/config/example_channels.json"
       doc="demo-set JSON file whose channels name the CSV columns (it may list no demos)"/>
  <arg name="record_path" doc="CSV file to write; {n} becomes 01, 02, ... (first free number)"/>
  <arg name="config" default="$(find btr_ros)/config/example.yaml" doc="node parameters (YAML)"/>
  <arg name="autostart" default="false" doc="start recording at once instead of on ~start"/>
  <arg name="node_name" default="btr_record"/>
  <arg name="sensors" default="sensors"/>
  <arg name="teleop" default="teleop" doc="topic of the std_msgs/Float64MultiArray teleoperation command"/>
  <arg name="cmd_vel" default="cmd_vel" doc="topic of the geometry_msgs/Twist teleoperation command"/>
  <arg name="output" default="screen"/>

  <node pkg="btr_ros" type="btr_node" name="$(arg node_name)" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="mode" value="record"/>
    <param name="demos" value="$(arg channels)"/>
    <param name="record_path" value="$(arg record_path)"/>
    <param name="autostart" value="$(arg autostart)"/>
    <remap from="sensors" to="$(arg sensors)"/>
    <remap from="teleop" to="$(arg teleop)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
