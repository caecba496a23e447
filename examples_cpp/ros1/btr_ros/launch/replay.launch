<!-- Replay demonstrations on the robot: btr_node in replay mode.
     roslaunch btr_ros replay.launch demos:=/path/to/demos.json [config:=my.yaml] -->
<launch>
  <arg name="demos" doc="demo-set JSON file (channels, params and the demonstrations)"/>
  <arg name="config" default="$(find btr_ros)/config/example.yaml" doc="node parameters (YAML)"/>
  <arg name="node_name" default="btr"/>
  <arg name="sensors" default="sensors" doc="topic of the std_msgs/Float64MultiArray sensor vector"/>
  <arg name="command" default="command" doc="topic of the std_msgs/Float64MultiArray motor command"/>
  <arg name="cmd_vel" default="cmd_vel" doc="topic of the geometry_msgs/Twist command"/>
  <arg name="output" default="screen"/>

  <node pkg="btr_ros" type="btr_node" name="$(arg node_name)" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="mode" value="replay"/>
    <param name="demos" value="$(arg demos)"/>
    <remap from="sensors" to="$(arg sensors)"/>
    <remap from="command" to="$(arg command)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
