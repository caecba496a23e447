// The two modes of btr_node: replay (default) and record.
#pragma once

#include <btr/btr.hpp>
#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/update_functions.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/Trigger.h>

#include <btr_demo_csv.hpp>
#include <btr_guards.hpp>
#include <btr_safety.hpp>
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "inputs.hpp"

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

class ReplayNode {
 public:
  ReplayNode(ros::NodeHandle &nh, ros::NodeHandle &pnh);  // throws ConfigError, btr::Error
  void shutdown();  // publishes the final zero command

 private:
  void on_input(std::size_t source);
  void on_timer(const ros::TimerEvent &);
  void on_held(const ros::TimerEvent &);
  void schedule_held(double t);
  void cycle(double now);  // step when allowed, then publish command or zeros
  std::string zero_reason(double now) const;  // why the output must be zero, "" = it need not
  void publish(const std::vector<double> &command);
  void publish_finished(bool finished);
  void note_reason(const std::string &reason);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper &status);
  bool on_reset(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res);
  bool on_start(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res);
  bool on_stop(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res);

  std::string demos_path_;
  btr::Model model_;
  btr::Replay replay_;
  std::vector<std::string> motor_names_;
  TwistMap twist_;
  double rate_;
  bool step_on_message_;
  bool running_;
  std::unique_ptr<SensorInputs> inputs_;
  std::unique_ptr<btr_safety::Monitor> monitor_;
  std::unique_ptr<btr_guards::StepLimiter> limiter_;  // ~step_on_message: at most one step per period
  std::unique_ptr<btr_guards::BlindSteps> blind_;     // ~max_blind_steps
  std::vector<double> command_, zeros_;

  ros::Publisher command_pub_, cmd_vel_pub_, finished_pub_;
  ros::ServiceServer reset_srv_, start_srv_, stop_srv_;
  ros::Timer timer_;
  ros::Timer held_timer_;  // ~step_on_message: steps a held message as soon as the limit allows
  diagnostic_updater::Updater updater_;
  double min_rate_, max_rate_;
  std::unique_ptr<diagnostic_updater::FrequencyStatus> step_rate_;

  int finished_published_ = -1;  // last value sent on `finished`, -1 = none yet
  std::string reason_;           // why the last output was zero ("" = replay command)
  std::uint64_t missing_readings_ = 0, errors_ = 0, zero_commands_ = 0;
  std::string last_error_;
};

class RecordNode {
 public:
  RecordNode(ros::NodeHandle &nh, ros::NodeHandle &pnh);  // throws ConfigError, btr::Error
  void shutdown();  // closes an open recording

 private:
  void on_input(std::size_t source);
  void on_timer(const ros::TimerEvent &);
  void sample(double now);
  bool start(std::string &message);
  bool stop(std::string &message);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper &status);

  std::vector<std::string> sensor_names_, motor_names_;
  std::string path_template_;
  double rate_;
  bool step_on_message_;
  TwistMap twist_;
  std::unique_ptr<SensorInputs> inputs_;
  std::unique_ptr<btr_safety::Monitor> monitor_;  // freshness of the sensor inputs
  double timeout_;
  std::vector<double> teleop_;                    // latest teleoperation command
  double teleop_time_ = -1.0;                     // ROS time it arrived, < 0 = none yet

  ros::Subscriber teleop_sub_;
  ros::ServiceServer start_srv_, stop_srv_;
  ros::Timer timer_;
  diagnostic_updater::Updater updater_;

  std::unique_ptr<btr_demo_csv::Writer> csv_;  // the recording, if one is open
  std::string path_;        // file being written, "" when not recording
  std::uint64_t rows_ = 0, skipped_ = 0, idle_ = 0, recordings_ = 0;
  std::string last_path_;
};

}  // namespace btr_ros
