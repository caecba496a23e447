// btr_record_node: records a demonstration CSV per ~start / ~stop from the
// robot's sensors (`sensors` and the ~adapters) and the teleoperation command
// (`teleop` or `cmd_vel`), sampled at ~rate or on each message of the first input.
#pragma once

#include <btr/btr.hpp>
#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/Trigger.h>

#include <btr_demo_csv.hpp>
#include <btr_safety.hpp>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "inputs.hpp"
#include "node_common.hpp"

namespace btr_ros {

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
