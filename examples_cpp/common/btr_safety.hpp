// btr_safety.hpp - when a replaying robot must be sent a zero command.
//
// Shared by the middleware programs (ROS 1 node, LCM programs) through the
// replay loop (btr_replay_loop.hpp); it depends on the C++ standard library
// only and knows nothing about messages or clocks: the caller passes the
// current time in seconds from any monotonic clock it likes (ROS time,
// std::chrono::steady_clock, message stamps), always the same one.
//
// Reason: why the output is a zero command, one value per cause; describe()
// names it and level() says how loudly to log it, so that a program logs and
// reports every reason the same way and a new reason needs no change in the
// programs.
//
// Monitor: the rules about the sensors and the replay's own state.
//
//   btr_safety::Monitor monitor(sensor_timeout_s, stop_on_finish, sources = 1, start_s = 0);
//   monitor.sensors_received(now_s, source = 0);  // a reading arrived on `source`
//   if (monitor.can_step(now_s)) {                // every source fresh, not stopped
//     if (replay.try_step(obs, cmd) >= 0) monitor.step_done(replay.finished()); else monitor.step_failed();
//   }
//   btr_safety::Reason r = monitor.zero_reason(now_s);
//   monitor.reset();                              // replay restarted
//   monitor.stale_source(now_s);                  // first stale source, for messages
//
// Rules, checked in this order by zero_reason():
//   error     the last replay step failed (cleared by the next successful step
//             or by reset());
//   stale     some source's last reading is older than sensor_timeout_s
//             (strictly: age > timeout); a source that never delivered counts
//             from start_s;
//   no_data   some source has not delivered yet, but start_s is less than
//             sensor_timeout_s ago;
//   finished  the replay reported finished and stop_on_finish is set
//             (latched until reset()).
// can_step() is true when no source is stale or missing and the finished latch
// does not stop the robot; an error does not block the next step (it is how
// the error clears). The other reasons (paused, blind, lost, shutdown) are the
// replay loop's and the program's. Shutdown is the caller's business: always
// publish a zero command on exit.
#pragma once

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace btr_safety {

// Why the output is a zero command (none: it is the replay's command).
enum class Reason {
  none,
  paused,    // the operator paused the replay (ROS ~stop)
  error,     // the last step failed, or a reading could not be used
  stale,     // a sensor input is older than the timeout
  no_data,   // a sensor input has not delivered yet (within the timeout of the start)
  finished,  // the replay finished and the program stops then
  blind,     // too many periods in a row without a reading that informs the replay
  lost,      // the lost detector (SPEC §16) found the replay lost: no demonstration explains the readings
  shutdown,  // the program is ending
};

inline const char *describe(Reason reason) {
  switch (reason) {
    case Reason::none: return "running";
    case Reason::paused: return "paused";
    case Reason::error: return "replay error";
    case Reason::no_data: return "no sensor data yet";
    case Reason::stale: return "sensors stale";
    case Reason::finished: return "replay finished";
    case Reason::blind: return "no reading that informs the replay";
    case Reason::lost: return "lost: the demonstrations do not explain the readings";
    case Reason::shutdown: return "shutting down";
  }
  return "unknown";
}

// How a program reports a reason: expected states (info), faults of the robot's
// inputs (warning), failures of the replay (error, logged where they happen).
enum class Level { info, warning, error };

inline Level level(Reason reason) {
  switch (reason) {
    case Reason::none:
    case Reason::paused:
    case Reason::no_data:
    case Reason::finished:
    case Reason::shutdown: return Level::info;
    case Reason::stale:
    case Reason::blind: return Level::warning;
    case Reason::error:
    case Reason::lost: return Level::error;
  }
  return Level::error;
}

class Monitor {
 public:
  Monitor(double sensor_timeout_s, bool stop_on_finish, std::size_t sources = 1, double start_s = 0.0)
      : timeout_(sensor_timeout_s), stop_on_finish_(stop_on_finish), start_(start_s), last_(sources, NAN) {
    if (!(sensor_timeout_s > 0.0) || !std::isfinite(sensor_timeout_s)) {
      throw std::invalid_argument("sensor timeout must be a positive number of seconds, got " +
                                  std::to_string(sensor_timeout_s));
    }
    if (sources == 0) throw std::invalid_argument("a safety monitor needs at least one sensor source");
  }

  // A reading arrived on `source` (0-based) at time `now_s`.
  void sensors_received(double now_s, std::size_t source = 0) { last_.at(source) = now_s; }

  // A replay step succeeded; `finished` is what the replay reported.
  void step_done(bool finished) {
    error_ = false;
    finished_ = finished_ || finished;
  }

  // A replay step (or another library call) failed.
  void step_failed() { error_ = true; }

  // The replay was restarted: forget errors and the finished latch (sensor
  // ages are kept: they describe the robot, not the replay).
  void reset() {
    error_ = false;
    finished_ = false;
  }

  Reason zero_reason(double now_s) const {
    if (error_) return Reason::error;
    if (stale(now_s)) return Reason::stale;
    if (!has_data()) return Reason::no_data;
    if (stopped_by_finish()) return Reason::finished;
    return Reason::none;
  }

  // True when the replay may be stepped with the latest readings.
  bool can_step(double now_s) const { return has_data() && !stale(now_s) && !stopped_by_finish(); }

  // True when any source's last reading (or, before its first one, start_s)
  // is older than the timeout.
  bool stale(double now_s) const { return stale_source(now_s) < last_.size(); }

  // Index of the first stale source, or sources() when none is stale.
  std::size_t stale_source(double now_s) const {
    for (std::size_t i = 0; i < last_.size(); ++i) {
      if (now_s - (std::isnan(last_[i]) ? start_ : last_[i]) > timeout_) return i;
    }
    return last_.size();
  }

  // True when every source has delivered at least one reading.
  bool has_data() const {
    for (double t : last_) {
      if (std::isnan(t)) return false;
    }
    return true;
  }

  bool finished() const { return finished_; }
  bool stopped_by_finish() const { return finished_ && stop_on_finish_; }
  double sensor_timeout() const { return timeout_; }
  std::size_t sources() const { return last_.size(); }

 private:
  double timeout_;
  bool stop_on_finish_;
  double start_;              // time the monitor started watching
  std::vector<double> last_;  // time of each source's last reading, NaN = none yet
  bool error_ = false;
  bool finished_ = false;
};

}  // namespace btr_safety
