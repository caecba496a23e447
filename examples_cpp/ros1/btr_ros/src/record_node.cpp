#include "record_node.hpp"

#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>

#include "params.hpp"

namespace btr_ros {

namespace {

double now() { return ros::Time::now().toSec(); }

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

RecordNode::RecordNode(ros::NodeHandle &nh, ros::NodeHandle &pnh) : updater_(nh, pnh) {
  refuse_unknown_params(params_of(record_only_params()), replay_only_params(), "btr_node (replay)");
  check_mode(pnh, "record", "replay", "btr_node");
  const std::string demos = demos_param(pnh);
  {
    const btr::Model model = load_demo_set(demos);  // only its channels are needed
    sensor_names_ = model.sensor_names();
    motor_names_ = model.motor_names();
  }
  try {
    btr_demo_csv::check_names(sensor_names_, motor_names_);
  } catch (const std::invalid_argument &e) {
    throw ConfigError(demos + ": " + e.what());
  }
  path_template_ = param<std::string>(pnh, "record_path", "");
  if (path_template_.empty()) {
    throw ConfigError("parameter ~record_path (where to write the demonstration CSV) is required");
  }
  rate_ = positive_param(pnh, "rate", 10.0);
  step_on_message_ = param<bool>(pnh, "step_on_message", false);
  timeout_ = positive_param(pnh, "sensor_timeout", 0.5);
  twist_ = read_twist_map(pnh, motor_names_);
  inputs_ = std::make_unique<SensorInputs>(nh, pnh, sensor_names_, [this](std::size_t s) { on_input(s); });
  monitor_ = std::make_unique<btr_safety::Monitor>(timeout_, false, inputs_->source_count(), now());
  teleop_.assign(motor_names_.size(), 0.0);

  const std::string teleop = param<std::string>(pnh, "teleop_input", "teleop");
  if (teleop == "teleop") {
    teleop_sub_ = nh.subscribe<std_msgs::Float64MultiArray>(
        "teleop", 10, [this](const std_msgs::Float64MultiArray::ConstPtr &msg) {
          if (msg->data.size() != teleop_.size()) {
            ROS_WARN_THROTTLE(1.0, "topic '%s': message with %zu values ignored, expected %zu (%s)",
                              teleop_sub_.getTopic().c_str(), msg->data.size(), teleop_.size(),
                              join(motor_names_).c_str());
            return;
          }
          teleop_ = msg->data;
          teleop_time_ = now();
        });
  } else if (teleop == "cmd_vel") {
    std::vector<std::string> unmapped;
    for (std::size_t m = 0; m < motor_names_.size(); ++m) {
      if (static_cast<long>(m) != twist_.linear && static_cast<long>(m) != twist_.angular) {
        unmapped.push_back(motor_names_[m]);
      }
    }
    if (!unmapped.empty()) {
      throw ConfigError("~teleop_input: cmd_vel needs every motor channel mapped by ~twist_linear / "
                        "~twist_angular; unmapped: " + join(unmapped));
    }
    teleop_sub_ = nh.subscribe<geometry_msgs::Twist>(
        "cmd_vel", 10, [this](const geometry_msgs::Twist::ConstPtr &msg) {
          if (twist_.linear >= 0) teleop_[static_cast<std::size_t>(twist_.linear)] = msg->linear.x;
          if (twist_.angular >= 0) teleop_[static_cast<std::size_t>(twist_.angular)] = msg->angular.z;
          teleop_time_ = now();
        });
  } else {
    throw ConfigError("parameter ~teleop_input must be 'teleop' (std_msgs/Float64MultiArray in motor order) or "
                      "'cmd_vel' (geometry_msgs/Twist), got '" + teleop + "'");
  }

  start_srv_ = pnh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
      "start", [this](std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
        res.success = start(res.message);
        return true;
      });
  stop_srv_ = pnh.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
      "stop", [this](std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
        res.success = stop(res.message);
        return true;
      });
  updater_.setHardwareID("btr " + btr::version());
  updater_.add("recorder", this, &RecordNode::diagnose);
  timer_ = nh.createTimer(ros::Duration(1.0 / rate_), &RecordNode::on_timer, this);

  std::vector<std::string> sources;
  for (std::size_t s = 0; s < inputs_->source_count(); ++s) sources.push_back(inputs_->source_name(s));
  sources.push_back("topic '" + teleop_sub_.getTopic() + "'");
  ROS_INFO("recording channels of %s from %s; %s", demos.c_str(), join(sources).c_str(),
           step_on_message_ ? "one sample per message of the first input"
                            : ("sampling at " + number(rate_) + " Hz").c_str());
  if (param<bool>(pnh, "autostart", false)) {
    std::string message;
    if (!start(message)) throw ConfigError("~autostart: " + message);
  } else {
    ROS_INFO("call ~start to begin a recording, ~stop to end it");
  }
}

void RecordNode::on_input(std::size_t source) {
  const double t = now();
  monitor_->sensors_received(t, source);
  if (step_on_message_ && source == 0) sample(t);
}

void RecordNode::on_timer(const ros::TimerEvent &) {
  if (!step_on_message_) sample(now());
  updater_.update();
}

void RecordNode::sample(double t) {
  if (path_.empty()) return;
  if (!monitor_->can_step(t)) {
    const std::size_t s = monitor_->stale_source(t);
    ROS_WARN_THROTTLE(2.0, "sample skipped: no recent message on %s",
                      s < inputs_->source_count() ? inputs_->source_name(s).c_str() : "a sensor input");
    ++skipped_;
    return;
  }
  const std::vector<double> &observation = inputs_->observation();
  for (std::size_t k = 0; k < observation.size(); ++k) {
    if (!std::isfinite(observation[k])) {
      ROS_WARN_THROTTLE(2.0, "sample skipped: sensor channel '%s' has no valid reading", sensor_names_[k].c_str());
      ++skipped_;
      return;
    }
  }
  // No recent teleoperation command: nobody drives the robot, so it stands
  // still; record that rather than leave a gap in the sampling.
  const bool driven = teleop_time_ >= 0.0 && t - teleop_time_ <= timeout_;
  if (!driven) {
    ROS_WARN_THROTTLE(2.0, "no teleoperation command on topic '%s' for %.2g s: recording zero commands",
                      teleop_sub_.getTopic().c_str(), timeout_);
    ++idle_;
  }
  const std::vector<double> zeros(teleop_.size(), 0.0);
  const std::vector<double> &motors = driven ? teleop_ : zeros;
  for (std::size_t m = 0; m < motors.size(); ++m) {
    if (!std::isfinite(motors[m])) {
      ROS_WARN_THROTTLE(2.0, "sample skipped: motor channel '%s' is not a finite number", motor_names_[m].c_str());
      ++skipped_;
      return;
    }
  }
  try {
    csv_->add(btr_demo_csv::microseconds(t), observation, motors);
  } catch (const std::exception &e) {
    ROS_ERROR("writing %s failed (%s): recording stopped", path_.c_str(), e.what());
    std::string message;
    stop(message);
    return;
  }
  ++rows_;
}

bool RecordNode::start(std::string &message) {
  if (!path_.empty()) {
    message = "already recording to " + path_;
    return false;
  }
  std::string path = path_template_;
  const std::size_t slot = path.find("{n}");
  if (slot != std::string::npos) {
    for (int n = 1; n <= 9999 && path == path_template_; ++n) {
      char num[8];
      std::snprintf(num, sizeof num, "%02d", n);
      std::string candidate = path_template_;
      candidate.replace(slot, 3, num);
      if (!std::filesystem::exists(candidate)) path = candidate;
    }
    if (path == path_template_) {
      message = "no free file name for ~record_path = " + path_template_;
      return false;
    }
  } else if (std::filesystem::exists(path)) {
    message = "refusing to overwrite " + path + " (remove it, or put {n} in ~record_path for numbered files)";
    return false;
  }
  try {
    csv_ = std::make_unique<btr_demo_csv::Writer>(path, sensor_names_, motor_names_);
  } catch (const std::exception &e) {
    message = e.what();
    return false;
  }
  path_ = path;
  rows_ = 0;
  skipped_ = 0;
  idle_ = 0;
  ++recordings_;
  message = "recording to " + path_;
  ROS_INFO("%s", message.c_str());
  return true;
}

bool RecordNode::stop(std::string &message) {
  if (path_.empty()) {
    message = "not recording";
    return false;
  }
  std::string failure;
  try {
    csv_->close();
  } catch (const std::exception &e) {
    failure = e.what();
  }
  csv_.reset();
  message = "wrote " + std::to_string(rows_) + " samples to " + path_;
  if (!failure.empty()) message += "; " + failure;
  if (skipped_ > 0) message += "; " + std::to_string(skipped_) + " skipped (sensors stale or invalid)";
  if (idle_ > 0) message += "; " + std::to_string(idle_) + " without teleoperation (zero command)";
  ROS_INFO("%s", message.c_str());
  if (rows_ < 2) ROS_WARN("%s holds fewer than 2 samples: it is not a usable demonstration", path_.c_str());
  last_path_ = path_;
  path_.clear();
  return true;
}

void RecordNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper &status) {
  using diagnostic_msgs::DiagnosticStatus;
  if (path_.empty()) {
    status.summary(DiagnosticStatus::OK, "idle");
  } else if (skipped_ > 0) {
    status.summary(DiagnosticStatus::WARN, "recording, samples skipped");
  } else {
    status.summary(DiagnosticStatus::OK, "recording");
  }
  status.add("file", path_.empty() ? last_path_ : path_);
  status.add("samples", rows_);
  status.add("skipped samples", skipped_);
  status.add("samples without teleoperation", idle_);
  status.add("recordings", recordings_);
}

void RecordNode::shutdown() {
  std::string message;
  if (!path_.empty()) stop(message);
}

}  // namespace btr_ros
