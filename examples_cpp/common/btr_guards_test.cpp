// Checks of the shared rules in btr_guards.hpp.
// Build: c++ -std=c++17 -Wall -Wextra -Werror -I../../testkit/cpp btr_guards_test.cpp -o btr_guards_test
#include "btr_guards.hpp"

#include "btr_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

using btr_check::expect;
using btr_check::throws;

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "",
                                     "Checks of the shared rules in btr_guards.hpp (closest names, step rate, "
                                     "blind steps, throttle).")) {
    return *status;
  }
  using namespace btr_guards;

  // Closest names.
  const std::vector<std::string> params = {"rate", "sensor_timeout", "stop_on_finish", "step_on_message"};
  expect(edit_distance("sensor_timout", "sensor_timeout") == 1, "one deletion");
  expect(edit_distance("rtae", "rate") == 1, "a transposition counts once");
  expect(edit_distance("", "abc") == 3, "distance to the empty string");
  expect(closest_name("sensor_timout", params) == "sensor_timeout", "closest to a missing letter");
  expect(closest_name("Step_On_Message", params) == "step_on_message", "case is ignored for the distance");
  expect(closest_name("x", {}).empty(), "no suggestion without names");
  expect(unknown_name_message("parameter", "sensor_timout", params) ==
             "unknown parameter 'sensor_timout'; did you mean 'sensor_timeout'?",
         "the message names the key and the closest one");
  expect(unknown_name_message("option", "sensor", {"sensors", "status"}, "--") ==
             "unknown option '--sensor'; did you mean '--sensors'?",
         "options are shown with their dashes");

  // Step rate: the schedule.
  StepLimiter limit(0.1);
  expect(limit.allows(5.0), "the first step is allowed");
  limit.stepped(5.0);
  expect(!limit.allows(5.04), "a step less than half a period after is not");
  expect(limit.allows(5.05), "half a period after, it is (jitter)");
  limit.hold();
  limit.hold();
  expect(limit.pending() && limit.held() == 2 && limit.dropped() == 1, "the latest held message replaces one");
  limit.stepped(5.05);
  expect(!limit.pending(), "stepping clears the held message");
  expect(!limit.allows(5.14) && limit.allows(5.15), "after an early step, the next is due from its booking");
  limit.rewind_if_before(1.0);
  expect(limit.allows(1.0), "time going backwards restarts the limit");
  StepLimiter epoch(0.09);
  epoch.stepped(1.7e9);
  expect(!epoch.allows(1.7e9 + 0.04), "epoch times: a step within half the period is not allowed");
  expect(epoch.allows(1.7e9 + 0.045), "epoch times: half a period later it is");
  StepLimiter none(0.0);
  none.stepped(1.0);
  expect(none.allows(1.0), "0 means no limit");
  expect(throws<std::invalid_argument>([] { StepLimiter bad(-1.0); }), "a negative period is refused");
  expect(throws<std::invalid_argument>([] { StepLimiter bad(NAN); }), "a NaN period is refused");

  // Step rate, generated timings: a program steps a message when allowed, else
  // holds it and steps it when it is due (polled every period / 50).
  std::mt19937_64 random(btr_check::seed(7));
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(random); };
  struct Run {
    std::vector<double> steps;  // step times
    std::size_t held = 0, dropped = 0;
  };
  auto run = [](double period, const std::vector<double> &arrivals) {
    StepLimiter l(period);
    Run r;
    std::size_t next = 0;
    const double end = arrivals.empty() ? 0.0 : arrivals.back() + 2.0 * period;
    for (double t = arrivals.empty() ? 0.0 : arrivals.front(); t <= end; t += period / 50.0) {
      for (; next < arrivals.size() && arrivals[next] <= t; ++next) {
        const double at = arrivals[next];
        if (l.allows(at)) {
          l.stepped(at);
          r.steps.push_back(at);
        } else {
          l.hold();
        }
      }
      if (l.pending() && l.allows(t)) {
        l.stepped(t);
        r.steps.push_back(t);
      }
    }
    r.held = l.held();
    r.dropped = l.dropped();
    return r;
  };
  // Never faster than the schedule: k steps after a step take (k - 1/2) periods at
  // least (give or take the clock's rounding, as StepLimiter::allows).
  auto respects_rate = [](double period, const std::vector<double> &steps) {
    for (std::size_t i = 0; i < steps.size(); ++i) {
      for (std::size_t j = i + 1; j < steps.size(); ++j) {
        const double least = (static_cast<double>(j - i) - StepLimiter::kJitterShare) * period;
        const double rounding = 1e-6 * period + 16.0 * std::numeric_limits<double>::epsilon() * std::fabs(steps[j]);
        if (steps[j] - steps[i] < least - rounding) return false;
      }
    }
    return true;
  };
  int jitter_ok = 0, late_ok = 0, slow_ok = 0, flood_ok = 0, bursts_ok = 0;
  const int trials = 300;
  for (int trial = 0; trial < trials; ++trial) {
    const double period = std::exp(uniform(std::log(0.001), std::log(2.0)));
    const double start = trial % 3 == 0 ? 1.7e9 + uniform(0.0, 1e6) : uniform(0.0, 1e4);
    const std::size_t n = 50 + static_cast<std::size_t>(random() % 150);
    // Nominal rate, each message up to a quarter period early or late.
    std::vector<double> jittered;
    for (std::size_t k = 0; k < n; ++k) {
      jittered.push_back(start + static_cast<double>(k) * period + uniform(-0.249, 0.249) * period);
    }
    std::sort(jittered.begin(), jittered.end());
    const Run j = run(period, jittered);
    jitter_ok += j.held == 0 && j.steps == jittered;
    // Exactly on time but for single messages up to half a period late.
    std::vector<double> late;
    for (std::size_t k = 0; k < n; ++k) {
      late.push_back(start + static_cast<double>(k) * period + (random() % 7 == 0 ? uniform(0.0, 0.49) * period : 0.0));
    }
    const Run l = run(period, late);
    late_ok += l.held == 0 && l.steps == late;
    // Slower than the rate, with jitter.
    std::vector<double> slow{start};
    for (std::size_t k = 1; k < n; ++k) slow.push_back(slow.back() + period * uniform(1.0, 3.0));
    const Run s = run(period, slow);
    slow_ok += s.held == 0 && s.steps == slow;
    // A flood: 10 to 100 messages a period for n / 10 periods.
    std::vector<double> flood{start};
    const double per = uniform(10.0, 100.0);
    while (flood.back() < start + static_cast<double>(n) / 10.0 * period) {
      flood.push_back(flood.back() + period / per * uniform(0.0, 2.0));
    }
    const Run f = run(period, flood);
    const double periods = (flood.back() - start) / period;
    flood_ok += respects_rate(period, f.steps) && static_cast<double>(f.steps.size()) <= periods + 2.5 &&
                static_cast<double>(f.steps.size()) >= periods - 1.0 && f.steps.back() >= flood.back();
    // Random bursts and pauses: the rate holds whatever the arrivals.
    std::vector<double> bursts{start};
    for (std::size_t k = 1; k < n; ++k) {
      bursts.push_back(bursts.back() + (random() % 4 == 0 ? uniform(0.0, 5.0) : uniform(0.0, 0.3)) * period);
    }
    const Run b = run(period, bursts);
    bursts_ok += respects_rate(period, b.steps) && !b.steps.empty() && b.steps.back() >= bursts.back();
  }
  expect(jitter_ok == trials, "a sensor at the rate with up to 1/4 period of jitter is stepped on every message: " +
                                  std::to_string(jitter_ok) + " of " + std::to_string(trials) + " runs");
  expect(late_ok == trials, "single messages up to 1/2 period late are stepped on arrival: " +
                                std::to_string(late_ok) + " of " + std::to_string(trials) + " runs");
  expect(slow_ok == trials, "a slower sensor is never held: " + std::to_string(slow_ok) + " of " +
                                std::to_string(trials) + " runs");
  expect(flood_ok == trials, "a flood is stepped once per period and its last message is stepped: " +
                                 std::to_string(flood_ok) + " of " + std::to_string(trials) + " runs");
  expect(bursts_ok == trials, "bursts and pauses: never faster than the schedule, the last message stepped: " +
                                  std::to_string(bursts_ok) + " of " + std::to_string(trials) + " runs");
  // The old rule (one period between two steps) held most messages of such a sensor.
  expect(run(0.1, {0.0, 0.099, 0.2, 0.299, 0.4}).held == 0, "a message 1 ms early is not held");

  // Blind steps: the weights say which readings inform.
  const std::vector<double> weights = {1.0, 0.0, 0.5};
  BlindSteps blind(2, weights);
  const std::vector<double> none_read = {NAN, NAN, NAN}, weight0_only = {NAN, 0.3, NAN}, one_read = {NAN, NAN, 0.3};
  expect(!blind.can_inform(none_read.data(), 3) && !blind.can_inform(weight0_only.data(), 3),
         "all missing, or a weight-0 reading only, cannot inform");
  expect(blind.can_inform(one_read.data(), 3), "a finite reading of weight > 0 can");
  expect(!blind.can_inform(one_read.data(), 2), "an observation of the wrong width cannot");
  const std::vector<double> infinite = {INFINITY, NAN, NAN};
  expect(!blind.can_inform(infinite.data(), 3), "an infinite reading cannot");
  for (int k = 0; k < 2; ++k) {
    expect(blind.admit(weight0_only.data(), 3), "the first max_blind blind periods are stepped");
    blind.stepped(true);
  }
  expect(!blind.blind(), "max_blind blind periods are not yet blind");
  expect(!blind.admit(none_read.data(), 3) && blind.blind(), "the next one is refused");
  expect(!blind.admit(weight0_only.data(), 3) && blind.refused() == 2, "and every one after it");
  expect(blind.admit(one_read.data(), 3), "an observation that can inform is stepped");
  blind.stepped(false);
  expect(blind.blind(), "its step failed: still blind");
  expect(blind.admit(one_read.data(), 3), "stepped again");
  blind.stepped(true);
  expect(!blind.blind() && blind.run() == 0, "its step succeeded: the count ends");
  blind.uninformed();
  expect(blind.run() == 1, "a period without a step counts");
  BlindSteps unlimited(0, weights);
  for (int i = 0; i < 100; ++i) {
    unlimited.admit(none_read.data(), 3);
    unlimited.stepped(true);
  }
  expect(unlimited.admit(none_read.data(), 3) && !unlimited.blind(), "0 means no limit");
  expect(default_max_blind_steps(10.0) == 20 && default_max_blind_steps(0.1) == 1, "two seconds' worth, at least 1");
  expect(default_max_blind_steps(1e300) == 1000000000000000000u, "and at most 10^18");

  // Throttle.
  Throttle throttle(1.0);
  std::uint64_t left_out = 99;
  expect(throttle.due(0.0, left_out) && left_out == 0, "the first line is written");
  expect(!throttle.due(0.5, left_out) && !throttle.due(0.9, left_out), "lines within the period are not");
  expect(throttle.due(1.0, left_out) && left_out == 2, "the next line counts the ones left out");

  return btr_check::finish();
}
