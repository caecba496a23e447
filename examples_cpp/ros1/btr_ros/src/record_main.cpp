// btr_record_node: records teleoperated demonstrations on a ROS 1 robot as
// demo CSV files, one per ~start / ~stop (replaying them is btr_node's).
#include "record_node.hpp"

namespace {

const char *const usage_text =
    "usage: rosrun btr_ros btr_record_node [ROS remappings, e.g. __ns:=/robot]  (private parameters ~NAME)\n"
    "\n"
    "Records demonstrations for Bayesian Trajectory Replay: the sensors and the teleoperation\n"
    "command, sampled into a demo CSV file per ~start / ~stop (replaying them: btr_node).\n"
    "Private parameters (an unknown one is refused, naming the closest known one; a parameter\n"
    "of btr_node is refused too):\n"
    "  ~demos             demo-set JSON file whose channels name the CSV columns (required; it\n"
    "                     may list no demonstrations)\n"
    "  ~record_path       CSV file to write (required); {n} becomes 01, 02, ... (first free number)\n"
    "  ~teleop_input      teleop (std_msgs/Float64MultiArray in motor order, default) or cmd_vel\n"
    "  ~rate              samples per second (default 10)\n"
    "  ~step_on_message   one sample per message of the first input (default false: a ~rate timer)\n"
    "  ~sensor_timeout    seconds after which an input is stale: no sample (default 0.5)\n"
    "  ~autostart         start recording at once (default false)\n"
    "  ~twist_linear, ~twist_angular  motor channels carried by cmd_vel\n"
    "  ~adapters          LaserScan sectors and IMU tilt inputs; ~sensor_channels: the sensors topic\n"
    "  ~diagnostic_period diagnostics period (s)\n"
    "  ~mode              record, or unset (kept from when one node did both; replay: btr_node)\n"
    "Topics: sensors (and the adapters' inputs), teleop or cmd_vel in; services ~start, ~stop.\n"
    "See examples_cpp/ros1/README.md.\n";

}  // namespace

int main(int argc, char **argv) {
  return btr_ros::run_node<btr_ros::RecordNode>(argc, argv, "btr_record_node", usage_text);
}
