<!-- Replay demonstrations on the robot: btr_node.
     roslaunch btr_ros replay.launch demos:=/path/to/demos.json [config:=my.yaml] [replay_config:=mine.yaml] -->
<launch>
  <arg name="demos" doc="demo-set JSON file (channels, params and the demonstrations)"/>
  <arg name="config" default="$(find btr_ros)/config/example.yaml"
       doc="parameters of both nodes: rate, inputs, adapters, cmd_vel (YAML)"/>
  <!-- The example's own replay parameters go with the example configuration only: another
       config keeps the node's defaults for them unless replay_config names a file. -->
  <arg name="replay_config"
       default="$(eval find('btr_ros') + '/config/example_replay.yaml' if arg('config') == find('btr_ros') + '/config/example.yaml' else '')"
       doc="btr_node's own parameters (YAML), loaded after config (default: example_replay.yaml with the example config)"/>
  <arg name="node_name" default="btr"/>
  <arg name="sensors" default="sensors" doc="topic of the std_msgs/Float64MultiArray sensor vector"/>
  <arg name="command" default="command" doc="topic of the std_msgs/Float64MultiArray motor command"/>
  <arg name="cmd_vel" default="cmd_vel" doc="topic of the geometry_msgs/Twist command"/>
  <arg name="output" default="screen"/>

  <node pkg="btr_ros" type="btr_node" name="$(arg node_name)" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval arg('replay_config') != '')" command="load" file="$(arg replay_config)"/>
    <param name="demos" value="$(arg demos)"/>
    <remap from="sensors" to="$(arg sensors)"/>
    <remap from="command" to="$(arg command)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
