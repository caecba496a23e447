// Checks of the shared rules in btr_guards.hpp.
// Build: c++ -std=c++17 -Wall -Wextra -Werror -I../../testkit/cpp btr_guards_test.cpp -o btr_guards_test
#include "btr_guards.hpp"

#include "btr_check.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

using btr_check::expect;

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(
          argc, argv, "", "Checks of the shared rules in btr_guards.hpp (closest names, step limit, blind steps, throttle).")) {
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

  // Step rate.
  StepLimiter limit(0.1);
  expect(limit.allows(5.0), "the first step is allowed");
  limit.stepped(5.0);
  expect(!limit.allows(5.05), "a step within the period is not");
  limit.hold();
  limit.hold();
  expect(limit.pending() && limit.held() == 2 && limit.dropped() == 1, "the latest held message replaces one");
  expect(limit.allows(5.1), "a step one period later is allowed");
  limit.stepped(5.1);
  expect(!limit.pending(), "stepping clears the held message");
  limit.rewind_if_before(1.0);
  expect(limit.allows(1.0), "time going backwards restarts the limit");
  StepLimiter epoch(0.09);
  epoch.stepped(1.7e9);
  expect(!epoch.allows(1.7e9 + 0.05), "epoch times: a step within the period is not allowed");
  expect(epoch.allows(1.7e9 + 0.09), "epoch times: one period later it is");
  StepLimiter none(0.0);
  none.stepped(1.0);
  expect(none.allows(1.0), "0 means no limit");
  bool threw = false;
  try {
    StepLimiter bad(-1.0);
  } catch (const std::invalid_argument &) {
    threw = true;
  }
  expect(threw, "a negative period is refused");
  threw = false;
  try {
    StepLimiter bad(NAN);
  } catch (const std::invalid_argument &) {
    threw = true;
  }
  expect(threw, "a NaN period is refused");

  // Blind steps.
  BlindSteps blind(2);
  const std::vector<double> none_read = {NAN, NAN}, one_read = {NAN, 0.3};
  expect(blind.admit(none_read) && blind.admit(none_read), "the first max_blind blind steps are taken");
  expect(!blind.admit(none_read) && blind.blind(), "the next one is refused");
  expect(!blind.admit(none_read) && blind.refused() == 2, "and every one after it");
  expect(blind.admit(one_read) && !blind.blind() && blind.run() == 0, "one reading ends it");
  expect(blind.admit(none_read), "the count starts again");
  BlindSteps unlimited(0);
  for (int i = 0; i < 100; ++i) unlimited.admit(none_read);
  expect(unlimited.admit(none_read) && !unlimited.blind(), "0 means no limit");
  expect(BlindSteps::all_missing({}), "an empty observation has no reading");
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
