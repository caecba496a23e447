#include <std_msgs/Bool.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "nodes.hpp"
#include "params.hpp"

namespace btr_ros {

namespace {

double now() { return ros::Time::now().toSec(); }

// With ~step_on_message, the shortest time between two steps as a share of
// the ~rate period.
constexpr double kStepPeriodShare = 0.9;

btr::Replay make_replay(const btr::Model &model, const std::string &path) {
  try {
    return btr::Replay(model);
  } catch (const btr::Error &e) {
    throw ConfigError("cannot replay the demo set ~demos = '" + path + "': " + e.what());
  }
}

}  // namespace

std::string demos_param(const ros::NodeHandle &pnh) {
  const std::string path = param<std::string>(pnh, "demos", "");
  if (path.empty()) throw ConfigError("parameter ~demos (path of the demo-set JSON file) is required");
  return path;
}

btr::Model load_demo_set(const std::string &path) {
  try {
    return btr::Model::from_file(path);
  } catch (const btr::Error &e) {
    throw ConfigError(std::string("cannot load the demo set (~demos): ") + e.what());
  }
}

TwistMap read_twist_map(const ros::NodeHandle &pnh, const std::vector<std::string> &motor_names) {
  TwistMap map;
  const std::string linear = param<std::string>(pnh, "twist_linear", "");
  const std::string angular = param<std::string>(pnh, "twist_angular", "");
  if (!linear.empty()) {
    map.linear = static_cast<long>(channel_index(motor_names, linear, "parameter ~twist_linear", "motor"));
  }
  if (!angular.empty()) {
    map.angular = static_cast<long>(channel_index(motor_names, angular, "parameter ~twist_angular", "motor"));
  }
  if (map.linear >= 0 && map.linear == map.angular) {
    throw ConfigError("parameters ~twist_linear and ~twist_angular both name motor channel '" + linear + "'");
  }
  return map;
}

ReplayNode::ReplayNode(ros::NodeHandle &nh, ros::NodeHandle &pnh)
    : demos_path_(demos_param(pnh)),
      model_(load_demo_set(demos_path_)),
      replay_(make_replay(model_, demos_path_)),
      motor_names_(model_.motor_names()),
      twist_(read_twist_map(pnh, motor_names_)),
      rate_(positive_param(pnh, "rate", 10.0)),
      step_on_message_(param<bool>(pnh, "step_on_message", false)),
      running_(param<bool>(pnh, "autostart", true)),
      updater_(nh, pnh) {
  refuse_unknown_params();
  const double timeout = positive_param(pnh, "sensor_timeout", 0.5);
  const bool stop_on_finish = param<bool>(pnh, "stop_on_finish", true);
  const std::uint64_t default_blind =
      std::min<std::uint64_t>(btr_guards::default_max_blind_steps(rate_), std::numeric_limits<int>::max());
  const int max_blind = count_param(pnh, "max_blind_steps", static_cast<int>(default_blind));
  blind_ = std::make_unique<btr_guards::BlindSteps>(static_cast<std::uint64_t>(max_blind));
  // ~step_on_message steps at most once per 0.9 / ~rate seconds of ROS time
  // (simulated time under /use_sim_time); the tenth is left for a driver's jitter.
  limiter_ = std::make_unique<btr_guards::StepLimiter>(step_on_message_ ? kStepPeriodShare / rate_ : 0.0);
  inputs_ = std::make_unique<SensorInputs>(nh, pnh, model_.sensor_names(), [this](std::size_t s) { on_input(s); });
  monitor_ = std::make_unique<btr_safety::Monitor>(timeout, stop_on_finish, inputs_->source_count(), now());
  zeros_.assign(model_.motor_count(), 0.0);
  command_ = zeros_;

  command_pub_ = nh.advertise<std_msgs::Float64MultiArray>("command", 10);
  if (twist_.any()) cmd_vel_pub_ = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
  finished_pub_ = nh.advertise<std_msgs::Bool>("finished", 1, true);
  publish_finished(false);
  reset_srv_ = pnh.advertiseService("reset", &ReplayNode::on_reset, this);
  start_srv_ = pnh.advertiseService("start", &ReplayNode::on_start, this);
  stop_srv_ = pnh.advertiseService("stop", &ReplayNode::on_stop, this);

  updater_.setHardwareID("btr " + btr::version());
  min_rate_ = max_rate_ = rate_;
  step_rate_ = std::make_unique<diagnostic_updater::FrequencyStatus>(
      diagnostic_updater::FrequencyStatusParam(&min_rate_, &max_rate_, 0.2, 10));
  updater_.add(*step_rate_);
  updater_.add("replay", this, &ReplayNode::diagnose);
  timer_ = nh.createTimer(ros::Duration(1.0 / rate_), &ReplayNode::on_timer, this);

  std::vector<std::string> sources;
  for (std::size_t s = 0; s < inputs_->source_count(); ++s) sources.push_back(inputs_->source_name(s));
  ROS_INFO("replaying %s: %zu demonstrations, %zu sensors from %s, %zu motors; %s at %.3g Hz%s", demos_path_.c_str(),
           model_.demo_count(), model_.sensor_count(), join(sources).c_str(), model_.motor_count(),
           step_on_message_ ? "one step per message of the first input, staleness checked" : "stepping", rate_,
           running_ ? "" : " (waiting for ~start)");
}

void ReplayNode::on_input(std::size_t source) {
  const double t = now();
  monitor_->sensors_received(t, source);
  if (step_on_message_ && source == 0) {
    limiter_->rewind_if_before(t);  // simulated time restarted
    if (limiter_->allows(t)) {
      limiter_->stepped(t);
      cycle(t);
    } else {
      // Too soon after the last step: the latest readings are kept and
      // stepped by the timer once the period has passed.
      limiter_->hold();
      ROS_WARN_THROTTLE(5.0, "messages on %s come faster than one per %.3g s: coalesced (latest kept), %llu so far",
                        inputs_->source_name(0).c_str(), limiter_->min_period(),
                        static_cast<unsigned long long>(limiter_->held()));
    }
  }
}

void ReplayNode::on_timer(const ros::TimerEvent &) {
  const double t = now();
  if (!step_on_message_) {
    cycle(t);
  } else if (limiter_->pending() && limiter_->allows(t)) {
    limiter_->stepped(t);
    cycle(t);
  } else if (!running_ || monitor_->zero_reason(t) == btr_safety::Reason::stale) {
    note_reason(zero_reason(t));
    publish(zeros_);
  }
  updater_.update();
}

void ReplayNode::cycle(double t) {
  if (running_ && monitor_->can_step(t)) {
    const std::vector<double> &observation = inputs_->observation();
    for (double v : observation) missing_readings_ += std::isnan(v) ? 1 : 0;
    if (!blind_->admit(observation)) {
      // Every reading missing for too long: zero commands, and the replay
      // keeps its state until a reading returns.
      ROS_WARN_THROTTLE(5.0, "every reading missing for %llu steps (~max_blind_steps %llu): not stepping",
                        static_cast<unsigned long long>(blind_->run()),
                        static_cast<unsigned long long>(blind_->limit()));
    } else {
      try {
        const bool finished = replay_.step(observation, command_);
        monitor_->step_done(finished);
        step_rate_->tick();
        publish_finished(finished);
      } catch (const std::exception &e) {  // btr::Error, or running out of memory
        monitor_->step_failed();
        ++errors_;
        if (last_error_ != e.what()) {
          ROS_ERROR("replay step failed, sending zero commands: %s", e.what());
        } else {
          ROS_ERROR_THROTTLE(5.0, "replay step failed, sending zero commands: %s", e.what());
        }
        last_error_ = e.what();
      }
    }
  }
  const std::string reason = zero_reason(t);
  note_reason(reason);
  publish(reason.empty() ? command_ : zeros_);
}

std::string ReplayNode::zero_reason(double t) const {
  if (!running_) return "paused by ~stop";
  const btr_safety::Reason r = monitor_->zero_reason(t);
  if (r == btr_safety::Reason::none) {
    if (blind_->blind()) {
      return "all readings missing for more than " + std::to_string(blind_->limit()) + " steps (~max_blind_steps)";
    }
    return "";
  }
  if (r == btr_safety::Reason::stale) {
    return std::string("sensors stale: ") + inputs_->source_name(monitor_->stale_source(t));
  }
  return btr_safety::describe(r);
}

void ReplayNode::note_reason(const std::string &reason) {
  if (reason == reason_) return;
  if (reason.empty()) {
    ROS_INFO("sending the replay's commands");
  } else if (reason == btr_safety::describe(btr_safety::Reason::finished)) {
    ROS_INFO("replay finished after %llu steps: sending zero commands",
             static_cast<unsigned long long>(replay_.step_count()));
  } else if (reason == "shutting down" || reason == btr_safety::describe(btr_safety::Reason::no_data) ||
             !running_) {  // expected: no warning
    ROS_INFO("sending zero commands: %s", reason.c_str());
  } else if (reason != btr_safety::describe(btr_safety::Reason::error)) {  // errors are logged where they occur
    ROS_WARN("sending zero commands: %s", reason.c_str());
  }
  reason_ = reason;
}

void ReplayNode::publish(const std::vector<double> &command) {
  std_msgs::Float64MultiArray msg;
  msg.layout.dim.resize(1);
  msg.layout.dim[0].label = "motors";
  msg.layout.dim[0].size = static_cast<std::uint32_t>(command.size());
  msg.layout.dim[0].stride = static_cast<std::uint32_t>(command.size());
  msg.data = command;
  command_pub_.publish(msg);
  if (twist_.any()) {
    geometry_msgs::Twist twist;
    if (twist_.linear >= 0) twist.linear.x = command[static_cast<std::size_t>(twist_.linear)];
    if (twist_.angular >= 0) twist.angular.z = command[static_cast<std::size_t>(twist_.angular)];
    cmd_vel_pub_.publish(twist);
  }
  if (&command == &zeros_) ++zero_commands_;
}

void ReplayNode::publish_finished(bool finished) {
  if (static_cast<int>(finished) == finished_published_) return;
  std_msgs::Bool msg;
  msg.data = finished;
  finished_pub_.publish(msg);
  finished_published_ = static_cast<int>(finished);
}

void ReplayNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper &status) {
  using diagnostic_msgs::DiagnosticStatus;
  const btr_safety::Reason r = monitor_->zero_reason(now());
  unsigned char level = DiagnosticStatus::OK;
  if (running_ && r == btr_safety::Reason::error) level = DiagnosticStatus::ERROR;
  if (running_ && (r == btr_safety::Reason::stale || r == btr_safety::Reason::no_data)) level = DiagnosticStatus::WARN;
  status.summary(level, reason_.empty() ? "replaying" : "zero commands: " + reason_);
  status.add("demo set", demos_path_);
  status.add("demonstrations", replay_.demo_count());
  status.add("steps", replay_.step_count());
  status.add("end probability", replay_.end_probability());
  status.add("finished", replay_.finished());
  const auto likely = replay_.most_likely();
  status.add("most likely demonstration", likely.first);
  status.add("most likely sample", likely.second);
  status.add("missing readings", missing_readings_);
  status.add("blind steps refused", blind_->refused());
  status.add("messages coalesced by the step rate limit", limiter_->held());
  const SensorInputs::Faults &faults = inputs_->faults();
  status.add("sensors messages of the wrong width", faults.wrong_width);
  status.add("invalid laser scans", faults.invalid_scans);
  status.add("invalid IMU orientations", faults.invalid_orientations);
  status.add("zero commands", zero_commands_);
  status.add("errors", errors_);
  status.add("last error", last_error_);
}

bool ReplayNode::on_reset(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
  try {
    replay_.reset();
  } catch (const btr::Error &e) {
    res.success = false;
    res.message = std::string("reset failed: ") + e.what();
    return true;
  }
  monitor_->reset();
  publish_finished(false);
  res.success = true;
  res.message = "replay restarted from the beginning of the demonstrations";
  ROS_INFO("%s", res.message.c_str());
  return true;
}

bool ReplayNode::on_start(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
  res.success = true;
  res.message = running_ ? "already running" : "replay running";
  running_ = true;
  return true;
}

bool ReplayNode::on_stop(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
  running_ = false;
  note_reason(zero_reason(now()));
  publish(zeros_);
  res.success = true;
  res.message = "replay paused, sending zero commands";
  return true;
}

void ReplayNode::shutdown() {
  note_reason("shutting down");
  publish(zeros_);
}

}  // namespace btr_ros
