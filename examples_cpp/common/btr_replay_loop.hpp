// btr_replay_loop.hpp - the replay loop of the robot programs (the ROS 1 node
// and btr-lcm-replay): which reading to step and when, and what to send back.
// The programs only move messages: they hand the loop each reading with the
// time of a clock of their choice (ROS time, a steady clock), always the same
// one, and publish the command it answers with.
//
//   btr_loop::ReplayLoop loop(replay, settings, now);
//   loop.received(now, source);                       // any input's message: fresh
//   btr_loop::Answer a = loop.reading(obs, n, now, tag);  // the stepping input's reading
//   if (a.kind != btr_loop::Kind::held) publish(*a.command);
//   if (auto a = loop.tick(now)) publish(*a->command);  // between messages: a held reading
//   if (auto r = loop.idle(now)) publish(loop.zeros());  // nothing to answer, but stop the robot
//
// The policy, in one place:
// - Rate (btr_guards::StepLimiter): at most one step per min_period on
//   average, with room for jitter; a reading that comes too soon is held (the
//   latest replaces an earlier one) and stepped by tick() once due. Each reading
//   gets at most one answer; a replaced one gets none.
// - Sensors (btr_safety::Monitor): stale or missing inputs, and a finished
//   replay with stop_on_finish, are not stepped: zero command.
// - Blind periods (btr_guards::BlindSteps): a period informs the replay when
//   its step succeeded with a finite reading of a channel of weight > 0; after
//   max_blind periods in a row that did not (failed steps, readings all
//   missing, only weight-0 readings, unusable messages) a reading that cannot
//   inform is not stepped (the replay keeps its state): zero command.
// - Lost (SPEC §16), with stop_when_lost: once a step leaves the replay's
//   lost detector `lost`, the output is zero until the operator says so: a
//   reset (the replay starts again), or resume_lost() once the detector reads
//   `tracking` again. Readings are still stepped meanwhile, so the detector
//   (and whoever watches the posterior) follows the robot; the stop does not
//   lift by itself when the evidence recovers.
// - Steps go through btr::Replay::try_step: a failed step allocates nothing
//   and throws nothing; it is answered with a zero command.
// - The output is zero for every btr_safety::Reason but none, in the order
//   paused, error, stale, no_data, finished, blind, lost.
#pragma once

#include <btr/btr.hpp>

#include <cmath>
#include <cstdio>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "btr_guards.hpp"
#include "btr_safety.hpp"

namespace btr_loop {

using btr_safety::Reason;

struct Settings {
  double sensor_timeout = 0.5;   // seconds: older inputs are stale
  bool stop_on_finish = true;    // zero commands once the replay has finished
  std::size_t sources = 1;       // sensor inputs watched for staleness
  double min_period = 0.0;       // seconds between steps on average (0 = no limit)
  std::uint64_t max_blind = 0;   // blind periods in a row before zero commands (0 = no limit)
  std::vector<double> weights;   // the sensors' weights (SPEC §2), in channel order
  bool zero_before_data = true;  // idle() asks for zero commands before the first reading too
  bool stop_when_lost = false;   // zero commands once the replay is found lost (needs lost_threshold)
  double lost_threshold = NAN;   // the model's lost_threshold (SPEC §8; NaN: no calibration)
};

// What the loop did with a reading.
enum class Kind {
  stepped,      // the replay took a step
  failed,       // the step failed (or the reading could not be used): zero command
  refused,      // not stepped: blind, the reading cannot inform
  not_stepped,  // not stepped: paused, sensors stale or missing, or finished
  held,         // too soon: kept for tick(); no answer now
};

struct Answer {
  Kind kind;
  Reason reason;                        // why the command is zero (none: the replay's)
  const std::vector<double> *command;   // what to send (the loop's storage); nullptr when held
  std::int64_t tag;                     // the caller's tag of the reading (e.g. its time stamp)
  bool finished;                        // the replay reports finished (its last step)
  bool new_error;                       // a failure whose message differs from the last one
};

class ReplayLoop {
 public:
  // Throws std::invalid_argument for settings that do not fit the replay.
  ReplayLoop(btr::Replay &replay, Settings settings, double start_s)
      : replay_(replay),
        settings_(std::move(settings)),
        monitor_(settings_.sensor_timeout, settings_.stop_on_finish, settings_.sources, start_s),
        limiter_(settings_.min_period),
        blind_(settings_.max_blind, settings_.weights),
        command_(replay.motor_count(), 0.0),
        zeros_(replay.motor_count(), 0.0),
        held_(replay.sensor_count(), NAN) {
    if (settings_.weights.size() != replay.sensor_count()) {
      throw std::invalid_argument("the replay loop needs one weight per sensor channel: " +
                                  std::to_string(settings_.weights.size()) + " for " +
                                  std::to_string(replay.sensor_count()) + " sensors");
    }
    if (settings_.stop_when_lost && !std::isfinite(settings_.lost_threshold)) {
      throw std::invalid_argument(
          "stopping when lost needs the lost detector's calibration, and the demo set has no lost_threshold "
          "(btr calibrate writes it)");
    }
  }

  // A message arrived on sensor input `source` at `now` (it is fresh).
  void received(double now, std::size_t source = 0) { monitor_.sensors_received(now, source); }

  // A reading of the stepping input: stepped when the rate allows, else held.
  Answer reading(const double *observation, std::size_t n, double now, std::int64_t tag = 0) {
    limiter_.rewind_if_before(now);  // a simulated clock restarted
    if (!limiter_.allows(now)) {
      limiter_.hold();
      held_.assign(observation, observation + n);
      held_tag_ = tag;
      return {Kind::held, Reason::none, nullptr, tag, false, false};
    }
    return cycle(observation, n, now, tag);
  }

  // Between messages: steps the held reading once it is due, and forgets it
  // when the sensors went stale meanwhile.
  std::optional<Answer> tick(double now) {
    if (!limiter_.pending()) return std::nullopt;
    const Reason r = monitor_.zero_reason(now);
    if (r == Reason::stale || r == Reason::no_data) {
      limiter_.clear();
      return std::nullopt;
    }
    if (!limiter_.allows(now)) return std::nullopt;
    return cycle(held_.data(), held_.size(), now, held_tag_);
  }

  // A reading that could not be used (a message that does not decode): a
  // failed, blind period, answered with a zero command.
  Answer fault(double now, std::int64_t tag = 0) {
    monitor_.step_failed();
    blind_.uninformed();
    ++errors_;
    return {Kind::failed, reason(now), &zeros_, tag, false, false};
  }

  // Why a zero command is due while there is no reading to answer (paused, or
  // sensors stale, or none yet with zero_before_data); nothing otherwise.
  std::optional<Reason> idle(double now) const {
    const Reason r = reason(now);
    if (r == Reason::paused || r == Reason::stale || (r == Reason::no_data && settings_.zero_before_data)) return r;
    return std::nullopt;
  }

  // The replay starts again from its initial state; the finished latch, the
  // lost stop and the last error are forgotten. Readings' freshness and the
  // blind count are kept: they describe the robot's sensors, not the run.
  // Returns the C status.
  btr_status reset() {
    const btr_status status = btr_replay_reset(replay_.get());
    if (status < 0) return status;
    monitor_.reset();
    last_error_.clear();
    lost_ = false;
    return status;
  }

  // Lifts the lost stop when the detector reads `tracking` again (the way
  // was cleared, the robot put back on a demonstrated path); false, and the
  // stop kept, while it still reads `lost`. True when there was no stop.
  bool resume_lost() {
    if (!lost_) return true;
    if (replay_.lost()) return false;
    lost_ = false;
    return true;
  }

  // ~stop / ~start: while paused nothing is stepped and the output is zero.
  void set_running(bool running) { running_ = running; }
  bool running() const { return running_; }

  // Why the output must be zero at `now` (none: the replay's command).
  Reason reason(double now) const {
    if (!running_) return Reason::paused;
    const Reason r = monitor_.zero_reason(now);
    if (r != Reason::none) return r;
    if (blind_.blind()) return Reason::blind;
    if (lost_) return Reason::lost;
    return Reason::none;
  }

  // The reason in words, with what the loop knows: the stale input (named by
  // `sources`, one per input) and the blind-period limit (named by `limit_name`).
  std::string explain(Reason r, double now, const std::vector<std::string> &sources = {},
                      const std::string &limit_name = "") const {
    std::string text = btr_safety::describe(r);
    if (r == Reason::stale) {
      const std::size_t s = monitor_.stale_source(now);
      if (s < sources.size()) text += ": " + sources[s];
    } else if (r == Reason::blind) {
      text += " for more than " + std::to_string(blind_.limit()) + " periods";
      if (!limit_name.empty()) text += " (" + limit_name + ")";
    } else if (r == Reason::lost) {
      text += " (mean surprise " + number(lost_statistic_) + " nats above lost_threshold " +
              number(settings_.lost_threshold) + " at step " + std::to_string(lost_step_) + ", now " +
              number(replay_.lost_statistic()) + (replay_.lost() ? ", still lost" : ", tracking again") + ")";
    }
    return text;
  }

  const std::vector<double> &zeros() const { return zeros_; }
  const std::vector<double> &command() const { return command_; }
  const btr::Replay &replay() const { return replay_; }
  double next_due(double now) const { return limiter_.next_allowed(now); }
  bool holding() const { return limiter_.pending(); }
  std::uint64_t held() const { return limiter_.held(); }        // readings not stepped on arrival
  std::uint64_t replaced() const { return limiter_.dropped(); }  // held readings replaced by a later one
  std::uint64_t refused() const { return blind_.refused(); }     // readings refused while blind
  std::uint64_t blind_run() const { return blind_.run(); }
  std::uint64_t blind_limit() const { return blind_.limit(); }
  std::uint64_t errors() const { return errors_; }               // failed steps and unusable readings
  std::uint64_t missing_readings() const { return missing_; }    // NaN readings among those considered
  const std::string &last_error() const { return last_error_; }
  double min_period() const { return limiter_.min_period(); }
  const btr_safety::Monitor &monitor() const { return monitor_; }
  bool stop_when_lost() const { return settings_.stop_when_lost; }
  double lost_threshold() const { return settings_.lost_threshold; }
  bool lost_stop() const { return lost_; }                  // zero commands for being lost
  std::uint64_t lost_stops() const { return lost_stops_; }  // times the replay was stopped for it

 private:
  // One period with `observation`: step it if every rule allows, then answer.
  Answer cycle(const double *observation, std::size_t n, double now, std::int64_t tag) {
    limiter_.stepped(now);
    if (!running_ || !monitor_.can_step(now)) return answer(Kind::not_stepped, now, tag);
    for (std::size_t k = 0; k < n; ++k) missing_ += std::isnan(observation[k]) ? 1 : 0;
    if (!blind_.admit(observation, n)) return answer(Kind::refused, now, tag);
    const btr_status status = replay_.try_step(observation, n, command_.data(), command_.size());
    blind_.stepped(status >= 0);
    if (status < 0) {
      monitor_.step_failed();
      ++errors_;
      const char *message = btr_last_error();
      const bool new_error = last_error_ != message;
      if (new_error) last_error_ = message;
      Answer a = answer(Kind::failed, now, tag);
      a.new_error = new_error;
      return a;
    }
    monitor_.step_done(status == BTR_FINISHED);
    if (settings_.stop_when_lost && !lost_ && replay_.lost()) {
      lost_ = true;
      lost_step_ = replay_.step_count();
      lost_statistic_ = replay_.lost_statistic();
      ++lost_stops_;
    }
    return answer(Kind::stepped, now, tag);
  }

  Answer answer(Kind kind, double now, std::int64_t tag) const {
    const Reason r = reason(now);
    return {kind, r, r == Reason::none ? &command_ : &zeros_, tag, replay_.finished(), false};
  }

  btr::Replay &replay_;
  Settings settings_;
  btr_safety::Monitor monitor_;
  btr_guards::StepLimiter limiter_;
  btr_guards::BlindSteps blind_;
  std::vector<double> command_, zeros_;
  std::vector<double> held_;  // the held reading
  std::int64_t held_tag_ = 0;
  bool running_ = true;
  std::uint64_t errors_ = 0, missing_ = 0;
  std::string last_error_;
  bool lost_ = false;            // stopped for being lost, until reset() or resume_lost()
  std::uint64_t lost_step_ = 0;  // the step that found it lost
  double lost_statistic_ = 0.0;  // the detector's statistic then
  std::uint64_t lost_stops_ = 0;

  static std::string number(double x) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", x);
    return text;
  }
};

}  // namespace btr_loop
