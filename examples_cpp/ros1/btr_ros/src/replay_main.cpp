// btr_node: teach and repeat for ROS 1 with Bayesian Trajectory Replay.
//   ~mode: replay (default) - follow the demonstrations in ~demos from live sensors;
//   ~mode: record           - write a demonstration CSV from sensors and teleoperation.
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <csignal>
#include <cstring>
#include <iostream>
#include <memory>

#include "nodes.hpp"
#include "params.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void request_stop(int) { g_stop = 1; }

const char *const usage_text =
    "usage: rosrun btr_ros btr_node [ROS remappings, e.g. __ns:=/robot]  (private parameters ~NAME)\n"
    "\n"
    "Teach and repeat with Bayesian Trajectory Replay. Private parameters (an unknown one is\n"
    "refused, naming the closest known one):\n"
    "  ~mode              replay (default) or record\n"
    "  ~demos             demo-set JSON file (required)\n"
    "  ~rate              steps (replay) or samples (record) per second (default 10)\n"
    "  ~step_on_message   step on each message of the first input, at most once per 0.9/~rate s\n"
    "                     of ROS time (default false: step on a ~rate timer)\n"
    "  ~sensor_timeout    seconds after which an input is stale: zero commands (default 0.5)\n"
    "  ~max_blind_steps   after this many steps with every reading missing, zero commands and\n"
    "                     no stepping until a reading returns (default 2 s worth at ~rate; 0 = off)\n"
    "  ~stop_on_finish    zero commands once the replay has finished (default true)\n"
    "  ~autostart         start replaying (recording) at once (default true for replay)\n"
    "  ~twist_linear, ~twist_angular  motor channels published on cmd_vel\n"
    "  ~adapters          LaserScan sectors and IMU tilt inputs; ~sensor_channels: the sensors topic\n"
    "  ~record_path, ~teleop_input    record mode\n"
    "  ~diagnostic_period diagnostics period (s)\n"
    "Topics: sensors, command, cmd_vel, finished; services ~reset, ~start, ~stop.\n"
    "See examples_cpp/ros1/README.md.\n";

}  // namespace

int main(int argc, char **argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::cout << usage_text;
      return 0;
    }
  }
  // Our own SIGINT handling: the node must still publish its zero command.
  ros::init(argc, argv, "btr_node", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  std::unique_ptr<btr_ros::ReplayNode> replay;
  std::unique_ptr<btr_ros::RecordNode> record;
  try {
    btr_ros::refuse_unknown_params();
    const std::string mode = btr_ros::param<std::string>(pnh, "mode", "replay");
    if (mode == "replay") {
      replay = std::make_unique<btr_ros::ReplayNode>(nh, pnh);
    } else if (mode == "record") {
      record = std::make_unique<btr_ros::RecordNode>(nh, pnh);
    } else {
      throw btr_ros::ConfigError("parameter ~mode must be 'replay' or 'record', got '" + mode + "'");
    }
  } catch (const std::exception &e) {  // ConfigError, btr::Error, invalid_argument
    ROS_FATAL("%s: %s", ros::this_node::getName().c_str(), e.what());
    ros::shutdown();
    return 2;
  }

  int status = 0;
  try {
    while (ros::ok() && !g_stop) {
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.05));
    }
  } catch (const std::exception &e) {  // whatever ends the loop, the robot is stopped
    ROS_FATAL("%s: unexpected failure: %s", ros::this_node::getName().c_str(), e.what());
    status = 1;
  } catch (...) {
    ROS_FATAL("%s: unexpected failure", ros::this_node::getName().c_str());
    status = 1;
  }

  if (replay) replay->shutdown();
  if (record) record->shutdown();
  ros::WallDuration(0.2).sleep();  // let the last messages leave
  ros::shutdown();
  return status;
}
