// btr_node: teach and repeat for ROS 1 with Bayesian Trajectory Replay.
//   ~mode: replay (default) - follow the demonstrations in ~demos from live sensors;
//   ~mode: record           - write a demonstration CSV from sensors and teleoperation.
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <csignal>
#include <iostream>
#include <memory>

#include "nodes.hpp"
#include "params.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void request_stop(int) { g_stop = 1; }

}  // namespace

int main(int argc, char **argv) {
  // Our own SIGINT handling: the node must still publish its zero command.
  ros::init(argc, argv, "btr_node", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  std::unique_ptr<btr_ros::ReplayNode> replay;
  std::unique_ptr<btr_ros::RecordNode> record;
  try {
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

  while (ros::ok() && !g_stop) {
    ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.05));
  }

  if (replay) replay->shutdown();
  if (record) record->shutdown();
  ros::WallDuration(0.2).sleep();  // let the last messages leave
  ros::shutdown();
  return 0;
}
