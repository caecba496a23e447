// What the replay node (btr_node) and the record node (btr_record_node) share:
// the demo set named by ~demos, the motor channels carried by cmd_vel, and
// main()'s run loop, which ends with the node's final zero command.
#pragma once

#include <btr/btr.hpp>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <csignal>
#include <cstring>
#include <exception>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "params.hpp"

namespace btr_ros {

// Motor channels carried by geometry_msgs/Twist (~twist_linear -> linear.x,
// ~twist_angular -> angular.z); -1 where not mapped.
struct TwistMap {
  long linear = -1;
  long angular = -1;
  bool any() const { return linear >= 0 || angular >= 0; }
};
TwistMap read_twist_map(const ros::NodeHandle &pnh, const std::vector<std::string> &motor_names);

// ~demos, required; and the demo set it names (ConfigError with the library's
// message when it cannot be loaded).
std::string demos_param(const ros::NodeHandle &pnh);
btr::Model load_demo_set(const std::string &path);

// Set by SIGINT / SIGTERM: the run loop ends, and the node still publishes.
inline volatile std::sig_atomic_t stop_requested = 0;
inline void request_stop(int) { stop_requested = 1; }

// main() of a node: --help, ros::init with our own SIGINT handling, the node
// made (a configuration error: exit status 2), callbacks until a stop signal
// or ros::shutdown, then node.shutdown() (the last message) whatever ended the
// loop (an unexpected exception: exit status 1).
template <class Node>
int run_node(int argc, char **argv, const char *default_name, const char *usage_text) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::cout << usage_text;
      return 0;
    }
  }
  ros::init(argc, argv, default_name, ros::init_options::NoSigintHandler);
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  std::unique_ptr<Node> node;
  try {
    node = std::make_unique<Node>(nh, pnh);
  } catch (const std::exception &e) {  // ConfigError, btr::Error, invalid_argument
    ROS_FATAL("%s: %s", ros::this_node::getName().c_str(), e.what());
    ros::shutdown();
    return 2;
  }

  int status = 0;
  try {
    while (ros::ok() && !stop_requested) {
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.05));
    }
  } catch (const std::exception &e) {  // whatever ends the loop, the robot is stopped
    ROS_FATAL("%s: unexpected failure: %s", ros::this_node::getName().c_str(), e.what());
    status = 1;
  } catch (...) {
    ROS_FATAL("%s: unexpected failure", ros::this_node::getName().c_str());
    status = 1;
  }
  node->shutdown();
  ros::WallDuration(0.2).sleep();  // let the last messages leave
  ros::shutdown();
  return status;
}

}  // namespace btr_ros
