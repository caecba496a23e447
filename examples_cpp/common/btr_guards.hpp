// btr_guards.hpp - rules shared by the middleware programs (ROS 1 node, LCM
// programs) beside btr_safety.hpp: refusing misspelt option and parameter
// names, limiting the step rate, stopping after too many blind steps, and
// throttling repeated log lines. Standard library only; times are seconds of
// whatever clock the caller uses (ROS time, which follows /clock under
// simulation, or a monotonic clock), always the same one.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace btr_guards {

// ---- unknown names -----------------------------------------------------------

// Edit distance (insertions, deletions, substitutions, transpositions of two
// neighbours) between a and b.
inline std::size_t edit_distance(const std::string &a, const std::string &b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

// The known name closest to `name` (case is ignored for the distance; the
// first of equally close names wins); "" when `known` is empty.
inline std::string closest_name(const std::string &name, const std::vector<std::string> &known) {
  auto lower = [](std::string s) {
    for (char &c : s) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
    return s;
  };
  std::string best;
  std::size_t best_distance = 0;
  for (const std::string &k : known) {
    const std::size_t distance = edit_distance(lower(name), lower(k));
    if (best.empty() || distance < best_distance) {
      best = k;
      best_distance = distance;
    }
  }
  return best;
}

// "unknown parameter 'sensor_timout'; did you mean 'sensor_timeout'?": `what`
// is the kind of name ("parameter", "option", "key"), `shown` how the name and
// the suggestion are written (e.g. with a leading "--").
inline std::string unknown_name_message(const std::string &what, const std::string &name,
                                        const std::vector<std::string> &known, const std::string &prefix = "") {
  std::string message = "unknown " + what + " '" + prefix + name + "'";
  const std::string best = closest_name(name, known);
  if (!best.empty()) message += "; did you mean '" + prefix + best + "'?";
  return message;
}

// ---- step rate ---------------------------------------------------------------

// Steps at most one per `min_period` seconds on average (0 = no limit), with
// room for a sensor's jitter. The rule is a virtual schedule (the generic cell
// rate algorithm): every step books the next period, from the later of the
// booked time and the step's own, and a message is due from half a period
// before its booking. So a sensor at the nominal rate whose messages each come
// up to a quarter period early or late (or one message up to half a period
// late) is stepped on every message, a slower sensor is never held, and a
// flood is stepped once per period after a second step half a period after
// the first: n steps never take less than n - 1.5 periods. A message that
// comes too soon is held as pending, replacing an earlier pending one (the
// latest readings win), and stepped once it is due. Counts what it held back.
class StepLimiter {
 public:
  // The share of the period a message may come early.
  static constexpr double kJitterShare = 0.5;

  explicit StepLimiter(double min_period_s) : min_period_(min_period_s) {
    if (!(min_period_s >= 0.0) || !std::isfinite(min_period_s)) {
      throw std::invalid_argument("the minimum step period must be a finite number of seconds >= 0, got " +
                                  std::to_string(min_period_s));
    }
  }

  // True when a step may be taken at `now_s`. Rounding errors of the clock's
  // value do not count (5.1 - 5.0 is one period of 0.1, and so is the
  // difference of two epoch times a period apart).
  bool allows(double now_s) const {
    if (min_period_ == 0.0 || !stepped_) return true;
    const double rounding = 1e-6 * min_period_ + 8.0 * std::numeric_limits<double>::epsilon() * std::fabs(now_s);
    return now_s >= next_allowed(now_s) - rounding;
  }

  // A step was taken at `now_s` (clears the pending message).
  void stepped(double now_s) {
    booked_ = (stepped_ ? std::max(booked_, now_s) : now_s) + min_period_;
    stepped_ = true;
    last_ = now_s;
    pending_ = false;
  }

  // A message arrived too early: hold it (the one held before is dropped).
  void hold() {
    if (pending_) ++dropped_;
    pending_ = true;
    ++held_;
  }

  // Forget the pending message (e.g. it can no longer be stepped).
  void clear() {
    if (pending_) ++dropped_;
    pending_ = false;
  }

  // The clock went backwards (a simulation restarted): the limit restarts.
  void rewind_if_before(double now_s) {
    if (stepped_ && now_s < last_) stepped_ = false;
  }

  bool pending() const { return pending_; }
  double min_period() const { return min_period_; }
  // The earliest time the next step may be taken (the clock's own value
  // before any step).
  double next_allowed(double now_s) const {
    return stepped_ ? booked_ - kJitterShare * min_period_ : now_s;
  }
  std::uint64_t held() const { return held_; }        // messages not stepped on arrival
  std::uint64_t dropped() const { return dropped_; }  // held messages replaced by a later one

 private:
  double min_period_;
  bool stepped_ = false;
  double last_ = 0.0;    // time of the last step
  double booked_ = 0.0;  // the next step's place on the schedule
  bool pending_ = false;
  std::uint64_t held_ = 0, dropped_ = 0;
};

// ---- blind steps -------------------------------------------------------------

// Counts the periods in a row that informed the replay of nothing, and stops
// stepping after `max_blind` of them (0 = no limit). A period informs when its
// step succeeded with a reading that weighs on the update: a finite value on a
// sensor channel whose weight (SPEC §6) is > 0. Every other period is blind: a
// failed step, an observation with every reading missing or only readings of
// weight-0 channels, a message that could not be read. After `max_blind`
// blind periods the next observation that cannot inform is not stepped (the
// replay keeps its state) and the program sends zero commands; an
// observation that can inform is still stepped, and ends the count if the
// step succeeds.
class BlindSteps {
 public:
  // `weights`: the demo set's sensor weights, in channel order.
  BlindSteps(std::uint64_t max_blind, std::vector<double> weights) : max_(max_blind), weights_(std::move(weights)) {}

  // True when `observation` has a reading that weighs on the update.
  bool can_inform(const double *observation, std::size_t n) const {
    if (n != weights_.size()) return false;
    for (std::size_t k = 0; k < n; ++k) {
      if (weights_[k] > 0.0 && std::isfinite(observation[k])) return true;
    }
    return false;
  }

  // Called with every observation about to be stepped: true when it may be.
  // A refused one is a blind period.
  bool admit(const double *observation, std::size_t n) {
    informing_ = can_inform(observation, n);
    if (max_ != 0 && run_ >= max_ && !informing_) {
      ++run_;
      ++refused_;
      return false;
    }
    return true;
  }

  // The step of the observation admitted last succeeded or failed.
  void stepped(bool succeeded) {
    if (succeeded && informing_) {
      run_ = 0;
    } else {
      ++run_;
    }
  }

  // A period without a step that informed nothing (a message that could not be read).
  void uninformed() { ++run_; }

  // True once more than max_blind periods in a row informed nothing.
  bool blind() const { return max_ != 0 && run_ > max_; }
  std::uint64_t run() const { return run_; }          // blind periods in a row
  std::uint64_t refused() const { return refused_; }  // observations refused in all
  std::uint64_t limit() const { return max_; }
  const std::vector<double> &weights() const { return weights_; }

 private:
  std::uint64_t max_;
  std::vector<double> weights_;
  std::uint64_t run_ = 0;
  std::uint64_t refused_ = 0;
  bool informing_ = false;  // the last admitted observation can inform
};

// Default of the blind-step limit: two seconds' worth of steps at `rate_hz`.
inline std::uint64_t default_max_blind_steps(double rate_hz) {
  return static_cast<std::uint64_t>(std::clamp(std::round(2.0 * rate_hz), 1.0, 1e18));
}

// ---- log throttling ----------------------------------------------------------

// A log line at most once per `period_s`; counts the ones left out.
class Throttle {
 public:
  explicit Throttle(double period_s = 1.0) : period_(period_s) {}

  // True when a line may be written at `now_s`; `suppressed` is then the
  // number of events left out since the last line.
  bool due(double now_s, std::uint64_t &suppressed) {
    ++events_;
    if (logged_ && now_s - last_ < period_ && now_s >= last_) {
      ++skipped_;
      return false;
    }
    logged_ = true;
    last_ = now_s;
    suppressed = skipped_;
    skipped_ = 0;
    return true;
  }

  std::uint64_t events() const { return events_; }

 private:
  double period_;
  bool logged_ = false;
  double last_ = 0.0;
  std::uint64_t skipped_ = 0, events_ = 0;
};

}  // namespace btr_guards
