// Checks of the zero-command rules in btr_safety.hpp.
// Build: c++ -std=c++17 -Wall -Wextra -Werror -I../../testkit/cpp btr_safety_test.cpp -o btr_safety_test
#include "btr_safety.hpp"

#include "btr_check.hpp"

#include <cstdio>
#include <set>
#include <string>
#include <stdexcept>

using btr_check::expect;

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "", "Checks of the zero-command rules in btr_safety.hpp.")) {
    return *status;
  }
  using btr_safety::Monitor;
  using btr_safety::Reason;

  Monitor m(0.5, true, 2);
  expect(m.zero_reason(0.0) == Reason::no_data, "no data before any reading");
  expect(!m.can_step(0.0), "no step before any reading");
  m.sensors_received(0.0, 0);
  expect(m.zero_reason(0.1) == Reason::no_data, "no data while one source is silent");
  expect(!m.can_step(0.1), "no step while one source is silent");
  m.sensors_received(0.1, 1);
  expect(m.zero_reason(0.2) == Reason::none, "running with fresh sources");
  expect(m.can_step(0.2), "step with fresh sources");
  expect(m.zero_reason(0.5) == Reason::none, "age equal to the timeout is not stale");
  expect(m.zero_reason(0.51) == Reason::stale, "source 0 older than the timeout");
  expect(m.stale_source(0.51) == 0, "source 0 named as stale");
  expect(m.stale_source(0.2) == m.sources(), "no stale source while fresh");
  m.sensors_received(0.55, 0);
  expect(m.zero_reason(0.6) == Reason::none, "fresh again after a new reading");

  m.step_failed();
  expect(m.zero_reason(0.6) == Reason::error, "error after a failed step");
  expect(m.can_step(0.6), "an error does not block the next step");
  m.step_done(false);
  expect(m.zero_reason(0.6) == Reason::none, "error cleared by a successful step");

  m.step_done(true);
  expect(m.zero_reason(0.6) == Reason::finished, "finished with stop_on_finish");
  expect(!m.can_step(0.6), "no step once finished with stop_on_finish");
  m.step_done(false);
  expect(m.zero_reason(0.6) == Reason::finished, "finished is latched");
  expect(m.zero_reason(2.0) == Reason::stale, "stale reported before finished");
  m.reset();
  expect(m.zero_reason(0.6) == Reason::none, "reset clears finished");

  Monitor late(0.5, true, 1, 10.0);
  expect(late.zero_reason(10.4) == Reason::no_data, "grace period counts from the start time");
  expect(late.zero_reason(10.6) == Reason::stale, "never delivered counts as stale after the timeout");

  Monitor keep_going(0.5, false);
  keep_going.sensors_received(0.0);
  keep_going.step_done(true);
  expect(keep_going.zero_reason(0.1) == Reason::none, "finished ignored without stop_on_finish");
  expect(keep_going.finished(), "finished still reported");

  // Every reason has its own words and a level; only none is not a zero command.
  const Reason reasons[] = {Reason::none,     Reason::paused,   Reason::error, Reason::stale,   Reason::no_data,
                            Reason::finished, Reason::blind,    Reason::lost,  Reason::shutdown};
  std::set<std::string> words;
  for (Reason r : reasons) words.insert(btr_safety::describe(r));
  expect(words.size() == sizeof reasons / sizeof reasons[0] && words.count("unknown") == 0,
         "every reason is described in its own words");
  expect(btr_safety::level(Reason::error) == btr_safety::Level::error &&
             btr_safety::level(Reason::stale) == btr_safety::Level::warning &&
             btr_safety::level(Reason::blind) == btr_safety::Level::warning &&
             btr_safety::level(Reason::lost) == btr_safety::Level::error &&
             btr_safety::level(Reason::finished) == btr_safety::Level::info,
         "errors are errors, input faults warnings, expected states information");

  bool threw = false;
  try {
    Monitor bad(0.0, true);
  } catch (const std::invalid_argument &) {
    threw = true;
  }
  expect(threw, "zero timeout rejected");
  threw = false;
  try {
    Monitor bad(0.5, true, 0);
  } catch (const std::invalid_argument &) {
    threw = true;
  }
  expect(threw, "zero sources rejected");

  return btr_check::finish();
}
