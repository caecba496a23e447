// btr_node: replays the demonstrations of ~demos on the robot, through the
// replay loop shared with btr-lcm-replay (examples_cpp/common/btr_replay_loop.hpp):
// readings in from `sensors` and the ~adapters, `command` and `cmd_vel` out,
// `finished` latched, the surprise and the lost detector's state, the
// posterior as a picture while someone looks (~posterior_image), diagnostics,
// a zero command whenever the loop says so (with ~stop_when_lost, when lost).
#pragma once

#include <btr/btr.hpp>
#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/update_functions.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Float64.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/Trigger.h>

#include <btr_replay_loop.hpp>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "inputs.hpp"
#include "node_common.hpp"
#include "posterior_image.hpp"

namespace btr_ros {

class ReplayNode {
 public:
  ReplayNode(ros::NodeHandle &nh, ros::NodeHandle &pnh);  // throws ConfigError, btr::Error
  void shutdown();  // publishes the final zero command

 private:
  void on_input(std::size_t source);
  void on_timer(const ros::TimerEvent &);
  void on_held(const ros::TimerEvent &);
  void schedule_held(double now);
  void send(const btr_loop::Answer &answer, double now);  // the loop's answer to a reading
  void publish(const std::vector<double> &command, btr_loop::Reason reason, double now);
  void publish_finished(bool finished);
  void publish_evidence();  // surprise, lost_statistic and (on change) lost, after a step
  void on_image(const ros::TimerEvent &);
  void note(btr_loop::Reason reason, double now);  // logs a change of the zero-command reason
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper &status);
  bool on_reset(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res);
  bool on_start(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res);
  bool on_stop(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res);

  std::string demos_path_;
  btr::Model model_;
  btr::Replay replay_;
  TwistMap twist_;
  double rate_;
  bool step_on_message_;
  std::unique_ptr<SensorInputs> inputs_;
  std::vector<std::string> source_names_;  // for messages
  std::unique_ptr<btr_loop::ReplayLoop> loop_;

  ros::Publisher command_pub_, cmd_vel_pub_, finished_pub_;
  ros::Publisher surprise_pub_, statistic_pub_, lost_pub_, image_pub_;
  ros::ServiceServer reset_srv_, start_srv_, stop_srv_;
  ros::Timer timer_;
  ros::Timer held_timer_;  // ~step_on_message: steps a held reading as soon as it is due
  diagnostic_updater::Updater updater_;
  double min_rate_, max_rate_;
  std::unique_ptr<diagnostic_updater::FrequencyStatus> step_rate_;
  ros::Timer image_timer_;  // ~posterior_image_rate: a picture when someone subscribes
  PosteriorImage picture_;
  sensor_msgs::Image image_msg_;
  std::uint64_t images_ = 0;
  double image_seconds_ = 0.0;  // time spent drawing and publishing pictures

  int finished_published_ = -1;  // last value sent on `finished`, -1 = none yet
  int lost_published_ = -1;      // last value sent on `lost`, -1 = none yet
  btr_loop::Reason reason_ = btr_loop::Reason::none;  // why the last output was zero
  std::uint64_t zero_commands_ = 0;
};

}  // namespace btr_ros
