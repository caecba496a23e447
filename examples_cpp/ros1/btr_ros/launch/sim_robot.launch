<!-- The simulated e-puck of btr-sim standing in for a robot, its drivers and its joystick, in
     real time on the robot's topics (sensors, teleop out; command, finished in). Nothing moves
     until asked: rosservice call /sim_robot/drive drives the next demonstration with the
     scripted teleoperator, /sim_robot/trial runs the next replay with btr_node driving.
     Record and replay with record.launch and replay.launch, config:= config/sim_epuck.yaml.
     roslaunch btr_ros sim_robot.launch btr_sim:=$PWD/target/release/btr-sim -->
<launch>
  <arg name="btr_sim" default="btr-sim" doc="the btr-sim executable"/>
  <arg name="task" default="go-to-room" doc="look, dead-end, go-to-room or complex"/>
  <arg name="demos" default="4" doc="demonstrations to drive, evenly across the task's conditions"/>
  <arg name="trials" default="2" doc="replays to run"/>
  <arg name="seed" default="2" doc="evaluation seed (the trials' placements and noise)"/>
  <arg name="out" default="$(env HOME)/btr-sim/ros-robot" doc="directory for the outcomes and the picture"/>

  <!-- a robot runs on the wall clock -->
  <param name="/use_sim_time" value="false"/>

  <node pkg="btr_ros" type="sim_robot.py" name="sim_robot" output="screen" required="true">
    <param name="btr_sim" value="$(arg btr_sim)"/>
    <param name="task" value="$(arg task)"/>
    <param name="demos" value="$(arg demos)"/>
    <param name="trials" value="$(arg trials)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="out" value="$(arg out)"/>
  </node>
</launch>
