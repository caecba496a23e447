<!-- Record one demonstration per ~start/~stop: btr_record_node.
     roslaunch btr_ros record.launch channels:=/path/to/channels.json record_path:=/tmp/run-{n}.csv -->
<launch>
  <arg name="channels" default="$(find btr_ros)/config/example_channels.json"
       doc="demo-set JSON file whose channels name the CSV columns (it may list no demos)"/>
  <arg name="record_path" doc="CSV file to write; {n} becomes 01, 02, ... (first free number)"/>
  <arg name="config" default="$(find btr_ros)/config/example.yaml"
       doc="parameters of both nodes: rate, inputs, adapters, cmd_vel (YAML)"/>
  <!-- The example's own record parameters go with the example configuration only: another
       config keeps the node's defaults for them unless record_config names a file. -->
  <arg name="record_config"
       default="$(eval find('btr_ros') + '/config/example_record.yaml' if arg('config') == find('btr_ros') + '/config/example.yaml' else '')"
       doc="btr_record_node's own parameters (YAML), loaded after config (default: example_record.yaml with the example config)"/>
  <arg name="autostart" default="false" doc="start recording at once instead of on ~start"/>
  <arg name="node_name" default="btr_record"/>
  <arg name="sensors" default="sensors"/>
  <arg name="teleop" default="teleop" doc="topic of the std_msgs/Float64MultiArray teleoperation command"/>
  <arg name="cmd_vel" default="cmd_vel" doc="topic of the geometry_msgs/Twist teleoperation command"/>
  <arg name="output" default="screen"/>

  <node pkg="btr_ros" type="btr_record_node" name="$(arg node_name)" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval arg('record_config') != '')" command="load" file="$(arg record_config)"/>
    <param name="demos" value="$(arg channels)"/>
    <param name="record_path" value="$(arg record_path)"/>
    <param name="autostart" value="$(arg autostart)"/>
    <remap from="sensors" to="$(arg sensors)"/>
    <remap from="teleop" to="$(arg teleop)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
