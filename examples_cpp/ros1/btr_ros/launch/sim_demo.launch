<!-- Teach and repeat with the simulated e-puck of btr-sim: the scripted teleoperator drives a few
     demonstrations while btr_record (btr_record_node) records them, then btr_node replays
     them in closed loop and the traces are drawn.
     roslaunch btr_ros sim_demo.launch task:=go-to-room btr_sim:=$PWD/target/release/btr-sim -->
<launch>
  <arg name="task" default="go-to-room" doc="look, dead-end, go-to-room or complex"/>
  <arg name="demos" default="8" doc="demonstrations to record, evenly across the task's conditions"/>
  <arg name="trials" default="8" doc="replays"/>
  <arg name="seed" default="2" doc="evaluation seed (the trials' placements and noise)"/>
  <arg name="clock" default="lockstep" doc="lockstep (simulated /clock) or realtime (10 Hz wall clock)"/>
  <arg name="out" default="$(env HOME)/btr-sim/ros-demo" doc="directory for the demonstrations and the picture"/>
  <arg name="btr_sim" default="btr-sim" doc="the btr-sim executable"/>
  <arg name="channels" default="$(find btr_ros)/config/sim_epuck_channels.json"/>

  <!-- lockstep: every node follows the simulated time the bridge publishes on /clock -->
  <param name="/use_sim_time" value="$(eval clock == 'lockstep')"/>

  <node pkg="btr_ros" type="btr_record_node" name="btr_record" output="screen">
    <param name="demos" value="$(arg channels)"/>
    <param name="record_path" value="$(arg out)/demos/run-{n}.csv"/>
    <param name="step_on_message" value="true"/>
    <param name="autostart" value="false"/>
  </node>

  <node pkg="btr_ros" type="sim_demo.py" name="btr_sim_demo" output="screen" required="true">
    <param name="task" value="$(arg task)"/>
    <param name="demos" value="$(arg demos)"/>
    <param name="trials" value="$(arg trials)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="clock" value="$(arg clock)"/>
    <param name="out" value="$(arg out)"/>
    <param name="btr_sim" value="$(arg btr_sim)"/>
    <param name="channels" value="$(arg channels)"/>
  </node>
</launch>
