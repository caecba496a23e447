<?xml version="1.0"?>
<package format="2">
  <name>btr_ros</name>
  <version>0.1.0</version>
  <description>
    Teach and repeat with Bayesian Trajectory Replay: btr_record_node records
    teleoperated demonstrations as CSV files and btr_node replays them on the
    robot, blending the recorded commands according to the live sensors. Links
    the installed btr library (libbtr.so) through its C++ wrapper.
  </description>
  <maintainer email="btr@example.org">btr developers</maintainer>
  <license>MIT</license>
  <license>Apache-2.0</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>std_srvs</depend>
  <depend>diagnostic_updater</depend>

  <exec_depend>rosbag</exec_depend>
  <test_depend>rospy</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>image_view</test_depend>
  <test_depend>rosunit</test_depend>
</package>
