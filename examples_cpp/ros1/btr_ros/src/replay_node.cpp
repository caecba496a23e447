#include "replay_node.hpp"

#include <std_msgs/Bool.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "params.hpp"

namespace btr_ros {

namespace {

double now() { return ros::Time::now().toSec(); }

// With ~step_on_message, the average time between two steps as a share of the
// ~rate period: a sensor a tenth faster than ~rate, or whose clock drifts, is
// still stepped on every message (and the loop leaves room for jitter).
constexpr double kStepPeriodShare = 0.9;

btr::Replay make_replay(const btr::Model &model, const std::string &path) {
  try {
    return btr::Replay(model);
  } catch (const btr::Error &e) {
    throw ConfigError("cannot replay the demo set ~demos = '" + path + "': " + e.what());
  }
}

// The demo set of ~demos with ~params over its own parameters.
btr::Model load_model(const std::string &path, const ros::NodeHandle &pnh) {
  btr::Model model = load_demo_set(path);
  apply_library_params(pnh, model);
  return model;
}

// At most this many pictures a second (~posterior_image_rate).
constexpr double kMaxImageRate = 10.0;

std::string number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", x);
  return text;
}

}  // namespace

ReplayNode::ReplayNode(ros::NodeHandle &nh, ros::NodeHandle &pnh)
    : demos_path_(demos_param(pnh)),
      model_(load_model(demos_path_, pnh)),
      replay_(make_replay(model_, demos_path_)),
      twist_(read_twist_map(pnh, model_.motor_names())),
      rate_(positive_param(pnh, "rate", 10.0)),
      step_on_message_(param<bool>(pnh, "step_on_message", false)),
      updater_(nh, pnh),
      picture_(replay_) {
  refuse_unknown_params(params_of(replay_only_params()), record_only_params(), "btr_record_node (recording)");
  check_mode(pnh, "replay", "record", "btr_record_node");
  btr_loop::Settings settings;
  settings.sensor_timeout = positive_param(pnh, "sensor_timeout", 0.5);
  settings.stop_on_finish = param<bool>(pnh, "stop_on_finish", true);
  const std::uint64_t default_blind =
      std::min<std::uint64_t>(btr_guards::default_max_blind_steps(rate_), std::numeric_limits<int>::max());
  settings.max_blind =
      static_cast<std::uint64_t>(count_param(pnh, "max_blind_steps", static_cast<int>(default_blind)));
  // ~step_on_message steps at most once per 0.9 / ~rate seconds of ROS time on
  // average (simulated time under /use_sim_time).
  settings.min_period = step_on_message_ ? kStepPeriodShare / rate_ : 0.0;
  settings.weights = model_.sensor_weights();
  // The lost stop (SPEC §16): on by default when the demo set is calibrated.
  settings.lost_threshold = model_.param("lost_threshold");
  settings.stop_when_lost = param<bool>(pnh, "stop_when_lost", std::isfinite(settings.lost_threshold));
  if (settings.stop_when_lost && !std::isfinite(settings.lost_threshold)) {
    throw ConfigError("parameter ~stop_when_lost is true, but the demo set (~demos) has no lost_threshold: "
                      "calibrate it (btr calibrate), or set ~params/lost_threshold");
  }
  const double image_rate = param<double>(pnh, "posterior_image_rate", 2.0);
  if (!(image_rate >= 0.0 && image_rate <= kMaxImageRate)) {
    throw ConfigError("parameter ~posterior_image_rate must be a number of pictures a second from 0 (none) to " +
                      number(kMaxImageRate) + ", got " + number(image_rate));
  }
  settings.zero_before_data = false;  // the ~rate timer sends zeros once the inputs are stale
  const bool running = param<bool>(pnh, "autostart", true);
  inputs_ = std::make_unique<SensorInputs>(nh, pnh, model_.sensor_names(), [this](std::size_t s) { on_input(s); });
  settings.sources = inputs_->source_count();
  for (std::size_t s = 0; s < inputs_->source_count(); ++s) source_names_.push_back(inputs_->source_name(s));
  loop_ = std::make_unique<btr_loop::ReplayLoop>(replay_, settings, now());
  loop_->set_running(running);

  command_pub_ = nh.advertise<std_msgs::Float64MultiArray>("command", 10);
  if (twist_.any()) cmd_vel_pub_ = nh.advertise<geometry_msgs::Twist>("cmd_vel", 10);
  finished_pub_ = nh.advertise<std_msgs::Bool>("finished", 1, true);
  publish_finished(false);
  surprise_pub_ = nh.advertise<std_msgs::Float64>("surprise", 10);
  statistic_pub_ = nh.advertise<std_msgs::Float64>("lost_statistic", 10);
  lost_pub_ = nh.advertise<std_msgs::Bool>("lost", 1, true);
  publish_evidence();
  if (image_rate > 0.0) {
    image_pub_ = pnh.advertise<sensor_msgs::Image>("posterior_image", 1);
    image_timer_ = nh.createTimer(ros::Duration(1.0 / image_rate), &ReplayNode::on_image, this);
  }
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
  held_timer_ = nh.createTimer(ros::Duration(1.0 / rate_), &ReplayNode::on_held, this, true, false);

  ROS_INFO("replaying %s: %zu demonstrations, %zu sensors from %s, %zu motors; %s at %.3g Hz%s", demos_path_.c_str(),
           model_.demo_count(), model_.sensor_count(), join(source_names_).c_str(), model_.motor_count(),
           step_on_message_ ? "one step per message of the first input, staleness checked" : "stepping", rate_,
           running ? "" : " (waiting for ~start)");
  if (settings.stop_when_lost) {
    ROS_INFO("stopping when lost: zero commands once the mean surprise exceeds lost_threshold %s (until ~reset, or "
             "~start once tracking again)", number(settings.lost_threshold).c_str());
  } else if (std::isfinite(settings.lost_threshold)) {
    ROS_WARN("~stop_when_lost is off: a lost replay (lost_threshold %s) is reported, not stopped",
             number(settings.lost_threshold).c_str());
  }
}

void ReplayNode::on_input(std::size_t source) {
  const double t = now();
  loop_->received(t, source);
  if (!step_on_message_ || source != 0) return;
  const std::vector<double> &observation = inputs_->observation();
  const btr_loop::Answer answer = loop_->reading(observation.data(), observation.size(), t);
  if (answer.kind != btr_loop::Kind::held) {
    send(answer, t);
    return;
  }
  // Too soon: the latest readings are kept and stepped as soon as they are due
  // (a one-shot timer on ROS time, so it follows /clock too).
  schedule_held(t);
  ROS_WARN_THROTTLE(5.0, "messages on %s come faster than one per %.3g s: coalesced (latest kept), %llu so far",
                    source_names_[0].c_str(), loop_->min_period(), static_cast<unsigned long long>(loop_->held()));
}

void ReplayNode::schedule_held(double t) {
  held_timer_.stop();
  held_timer_.setPeriod(ros::Duration(std::max(1e-6, loop_->next_due(t) - t)));
  held_timer_.start();
}

void ReplayNode::on_held(const ros::TimerEvent &) {
  const double t = now();
  if (const std::optional<btr_loop::Answer> answer = loop_->tick(t)) {
    send(*answer, t);
  } else if (loop_->holding()) {
    schedule_held(t);
  }
}

void ReplayNode::on_timer(const ros::TimerEvent &) {
  const double t = now();
  if (!step_on_message_) {
    const std::vector<double> &observation = inputs_->observation();
    send(loop_->reading(observation.data(), observation.size(), t), t);
  } else if (const std::optional<btr_loop::Answer> answer = loop_->tick(t)) {
    send(*answer, t);
  } else if (const std::optional<btr_loop::Reason> reason = loop_->idle(t)) {
    publish(loop_->zeros(), *reason, t);
  }
  updater_.update();
}

void ReplayNode::send(const btr_loop::Answer &answer, double t) {
  switch (answer.kind) {
    case btr_loop::Kind::stepped:
      step_rate_->tick();
      publish_finished(answer.finished);
      publish_evidence();
      break;
    case btr_loop::Kind::failed:
      if (answer.new_error) {
        ROS_ERROR("replay step failed, sending zero commands: %s", loop_->last_error().c_str());
      } else {
        ROS_ERROR_THROTTLE(5.0, "replay step failed, sending zero commands: %s", loop_->last_error().c_str());
      }
      break;
    case btr_loop::Kind::refused:
      // The replay keeps its state until a reading that informs it returns.
      ROS_WARN_THROTTLE(5.0, "no reading that informs the replay for %llu periods (~max_blind_steps %llu): not "
                        "stepping", static_cast<unsigned long long>(loop_->blind_run()),
                        static_cast<unsigned long long>(loop_->blind_limit()));
      break;
    case btr_loop::Kind::not_stepped:
    case btr_loop::Kind::held: break;
  }
  publish(*answer.command, answer.reason, t);
}

void ReplayNode::note(btr_loop::Reason reason, double t) {
  if (reason == reason_) return;
  reason_ = reason;
  if (reason == btr_loop::Reason::none) {
    ROS_INFO("sending the replay's commands");
    return;
  }
  const std::string text = loop_->explain(reason, t, source_names_, "~max_blind_steps");
  if (reason == btr_loop::Reason::lost) {
    ROS_ERROR("sending zero commands: %s; ~reset starts the replay again, ~start resumes once the detector reads "
              "tracking", text.c_str());
    return;
  }
  switch (btr_safety::level(reason)) {
    case btr_safety::Level::info:
      ROS_INFO("sending zero commands: %s", text.c_str());
      break;
    case btr_safety::Level::warning: ROS_WARN("sending zero commands: %s", text.c_str()); break;
    case btr_safety::Level::error: break;  // logged where it happens
  }
}

void ReplayNode::publish(const std::vector<double> &command, btr_loop::Reason reason, double t) {
  note(reason, t);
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
  if (reason != btr_loop::Reason::none) ++zero_commands_;
}

void ReplayNode::publish_finished(bool finished) {
  if (static_cast<int>(finished) == finished_published_) return;
  std_msgs::Bool msg;
  msg.data = finished;
  finished_pub_.publish(msg);
  finished_published_ = static_cast<int>(finished);
}

void ReplayNode::publish_evidence() {
  std_msgs::Float64 value;
  value.data = replay_.surprise();
  surprise_pub_.publish(value);
  value.data = replay_.lost_statistic();
  statistic_pub_.publish(value);
  const bool lost = replay_.lost();
  if (static_cast<int>(lost) == lost_published_) return;
  if (lost && !loop_->stop_when_lost()) {
    ROS_WARN("the replay is lost (mean surprise %s above lost_threshold %s), and ~stop_when_lost is off: still "
             "sending its commands", number(replay_.lost_statistic()).c_str(), number(loop_->lost_threshold()).c_str());
  } else if (!lost && lost_published_ == 1) {
    ROS_INFO("the lost detector reads tracking again (mean surprise %s)", number(replay_.lost_statistic()).c_str());
  }
  std_msgs::Bool msg;
  msg.data = lost;
  lost_pub_.publish(msg);
  lost_published_ = static_cast<int>(lost);
}

// A picture of the posterior, only while someone subscribes: without a
// subscriber the timer costs a subscriber count.
void ReplayNode::on_image(const ros::TimerEvent &) {
  if (image_pub_.getNumSubscribers() == 0) return;
  const auto start = std::chrono::steady_clock::now();
  const Rgb &image = picture_.render(replay_);
  image_msg_.header.stamp = ros::Time::now();
  image_msg_.height = image.height;
  image_msg_.width = image.width;
  image_msg_.encoding = "rgb8";
  image_msg_.is_bigendian = 0;
  image_msg_.step = 3 * image.width;
  image_msg_.data = image.data;
  image_pub_.publish(image_msg_);
  ++images_;
  image_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void ReplayNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper &status) {
  using diagnostic_msgs::DiagnosticStatus;
  const double t = now();
  const btr_loop::Reason r = loop_->reason(t);
  unsigned char level = DiagnosticStatus::OK;
  if (btr_safety::level(r) == btr_safety::Level::error) level = DiagnosticStatus::ERROR;
  // An input at fault, or not delivering yet.
  if (btr_safety::level(r) == btr_safety::Level::warning || r == btr_loop::Reason::no_data) {
    level = DiagnosticStatus::WARN;
  }
  std::string summary = r == btr_loop::Reason::none
                            ? "replaying"
                            : "zero commands: " + loop_->explain(r, t, source_names_, "~max_blind_steps");
  if (r == btr_loop::Reason::lost) {
    summary += "; ~reset starts the replay again, ~start resumes once tracking";
  } else if (r == btr_loop::Reason::none && replay_.lost()) {
    // Reported, not stopped: a fault the operator must see.
    level = DiagnosticStatus::WARN;
    summary = "replaying, but lost: the demonstrations do not explain the readings (mean surprise " +
              number(replay_.lost_statistic()) + " above lost_threshold " + number(loop_->lost_threshold()) +
              "; ~stop_when_lost is off)";
  }
  status.summary(level, summary);
  status.add("demo set", demos_path_);
  status.add("demonstrations", replay_.demo_count());
  status.add("steps", replay_.step_count());
  status.add("end probability", replay_.end_probability());
  status.add("finished", replay_.finished());
  std::size_t demo = 0, sample = 0;
  if (btr_replay_most_likely(replay_.get(), &demo, &sample) == BTR_OK) {
    status.add("most likely demonstration", demo);
    status.add("most likely sample", sample);
  }
  status.add("surprise", replay_.surprise());
  status.add("lost statistic", replay_.lost_statistic());
  status.add("lost threshold", std::isfinite(loop_->lost_threshold()) ? number(loop_->lost_threshold())
                                                                       : std::string("none (no calibration)"));
  status.add("lost", replay_.lost());
  status.add("stop when lost", loop_->stop_when_lost());
  status.add("stopped for being lost", loop_->lost_stops());
  status.add("posterior images published", images_);
  if (images_ > 0) status.add("posterior image mean time (ms)", number(1e3 * image_seconds_ / images_));
  status.add("missing readings", loop_->missing_readings());
  status.add("blind steps refused", loop_->refused());
  status.add("messages coalesced by the step rate limit", loop_->held());
  const SensorInputs::Faults &faults = inputs_->faults();
  status.add("sensors messages of the wrong width", faults.wrong_width);
  status.add("invalid laser scans", faults.invalid_scans);
  status.add("invalid IMU orientations", faults.invalid_orientations);
  status.add("zero commands", zero_commands_);
  status.add("errors", loop_->errors());
  status.add("last error", loop_->last_error());
}

bool ReplayNode::on_reset(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
  if (loop_->reset() < 0) {
    res.success = false;
    res.message = std::string("reset failed: ") + btr_last_error();
    return true;
  }
  publish_finished(false);
  publish_evidence();
  res.success = true;
  res.message = "replay restarted from the beginning of the demonstrations";
  ROS_INFO("%s", res.message.c_str());
  return true;
}

bool ReplayNode::on_start(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
  const bool was_running = loop_->running(), was_lost = loop_->lost_stop();
  const bool lifted = loop_->resume_lost();
  loop_->set_running(true);
  if (!lifted) {
    const double t = now();
    res.success = false;
    res.message = "still lost, sending zero commands: " + loop_->explain(btr_loop::Reason::lost, t) +
                  "; ~reset starts the replay again from the beginning";
    ROS_WARN("~start: %s", res.message.c_str());
    return true;
  }
  res.success = true;
  res.message = was_lost ? "resumed: the lost detector reads tracking again"
                         : (was_running ? "already running" : "replay running");
  if (was_lost) ROS_INFO("%s", res.message.c_str());
  return true;
}

bool ReplayNode::on_stop(std_srvs::Trigger::Request &, std_srvs::Trigger::Response &res) {
  loop_->set_running(false);
  const double t = now();
  publish(loop_->zeros(), loop_->reason(t), t);
  res.success = true;
  res.message = "replay paused, sending zero commands";
  return true;
}

void ReplayNode::shutdown() { publish(loop_->zeros(), btr_loop::Reason::shutdown, now()); }

}  // namespace btr_ros
