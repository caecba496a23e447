// Checks of the robot programs' replay loop (btr_replay_loop.hpp) without any
// middleware: a real replay of the library, a clock in the test's hands.
// Build: c++ -std=c++17 -Wall -Wextra -Werror -I../../testkit/cpp -IPREFIX/include
//        btr_replay_loop_test.cpp -LPREFIX/lib -lbtr -o btr_replay_loop_test
// Run: btr_replay_loop_test [FOLDER] (FOLDER receives a scratch demo-set file).
#include "btr_replay_loop.hpp"

#include "btr_demo_set.hpp"

#include "btr_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

using btr_check::expect;
using btr_loop::Answer;
using btr_loop::Kind;
using btr_loop::ReplayLoop;
using btr_loop::Reason;
using btr_loop::Settings;

namespace {

const double nan = std::numeric_limits<double>::quiet_NaN();
const double inf = std::numeric_limits<double>::infinity();

// Three sensors: s0 (weight 1), s1 (weight 0: it never weighs on the update),
// s2 (weight 0.5); two motors whose recorded commands are never zero, so a
// zero command is the loop's, not the replay's.
const std::vector<double> kWeights = {1.0, 0.0, 0.5};

btr::Model model() {
  btr::Model m = btr::Model::from_channels({
      {"s0", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, kWeights[0]},
      {"s1", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, kWeights[1]},
      {"s2", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, kWeights[2]},
      {"m0", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0},
      {"m1", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0},
  });
  for (int demo = 0; demo < 2; ++demo) {
    std::vector<double> sensors, motors;
    for (int t = 0; t < 40; ++t) {
      const double x = 0.02 * t + 0.1 * demo;
      sensors.insert(sensors.end(), {x, 1.0 - x, 0.5 + 0.01 * t});
      motors.insert(motors.end(), {0.3 + 0.01 * t, demo == 0 ? 0.5 : 0.8});
    }
    m.add_demo(sensors, motors, 40);
  }
  return m;
}

Settings settings(std::uint64_t max_blind, double min_period = 0.0) {
  Settings s;
  s.sensor_timeout = 1e6;
  s.stop_on_finish = false;
  s.min_period = min_period;
  s.max_blind = max_blind;
  s.weights = kWeights;
  return s;
}

bool is_zero(const std::vector<double> &command) {
  for (double v : command) {
    if (v != 0.0) return false;
  }
  return true;
}

bool all_finite(const std::vector<double> &command) {
  for (double v : command) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// ---- the blind-period rule over random interleavings --------------------------

// The readings a robot's driver may send in one period.
enum class Sent {
  all_missing,  // every reading NaN
  weight0,      // only the weight-0 channel has a reading
  informative,  // a finite reading of a weight > 0 channel
  infinite,     // an infinite reading (the step fails), with or without informative ones
  short_vector, // one value too few (the step fails)
  unreadable,   // a message that could not be decoded (loop.fault)
};

struct Period {
  Sent sent;
  std::vector<double> values;
};

Period draw(std::mt19937_64 &random) {
  std::uniform_real_distribution<double> value(0.0, 1.0);
  auto maybe = [&](double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(random) < p; };
  // Mostly readings that cannot inform, so that runs pass the limit.
  const Sent kinds[] = {Sent::all_missing, Sent::all_missing, Sent::weight0, Sent::weight0, Sent::weight0,
                        Sent::infinite,    Sent::infinite,    Sent::informative, Sent::short_vector, Sent::unreadable};
  Period p{kinds[random() % (sizeof kinds / sizeof kinds[0])], {nan, nan, nan}};
  switch (p.sent) {
    case Sent::all_missing: break;
    case Sent::weight0: p.values[1] = value(random); break;
    case Sent::informative:
      p.values[random() % 2 == 0 ? 0 : 2] = value(random);
      for (double &v : p.values) {
        if (std::isnan(v) && maybe(0.5)) v = value(random);
      }
      break;
    case Sent::infinite:
      for (double &v : p.values) {
        if (maybe(0.5)) v = value(random);
      }
      p.values[random() % 3] = random() % 2 == 0 ? inf : -inf;
      break;
    case Sent::short_vector:
      p.values = {value(random), value(random)};
      break;
    case Sent::unreadable: break;
  }
  return p;
}

// True when the period's values hold a finite reading of a weight > 0 channel.
bool can_inform(const Period &p) {
  if (p.sent == Sent::unreadable || p.values.size() != kWeights.size()) return false;
  for (std::size_t k = 0; k < p.values.size(); ++k) {
    if (kWeights[k] > 0.0 && std::isfinite(p.values[k])) return true;
  }
  return false;
}

bool fails(const Period &p) {
  return p.sent == Sent::infinite || p.sent == Sent::short_vector || p.sent == Sent::unreadable;
}

// The rule, stated on what was sent: a period informs when its step succeeds
// with a reading that can inform. Once `limit` periods in a row have informed
// nothing, a period that cannot inform is not stepped and gets a zero command;
// a failing period always gets one; every other period is stepped and gets the
// replay's command.
void interleavings(std::uint64_t seed) {
  std::mt19937_64 random(seed);
  int trials = 0, mismatches = 0;
  std::string first_mismatch;
  for (int trial = 0; trial < 400; ++trial, ++trials) {
    const std::uint64_t limit = 1 + random() % 8;
    const bool paced = trial % 2 == 1;  // readings on a jittered schedule, through the rate limit
    const double period = 0.1;
    btr::Model m = model();
    btr::Replay replay(m);
    ReplayLoop loop(replay, settings(limit, paced ? period : 0.0), 0.0);
    std::uint64_t uninformed = 0;  // periods in a row that informed nothing, before this one
    const int periods = 40 + static_cast<int>(random() % 160);
    for (int k = 0; k < periods; ++k) {
      const Period p = draw(random);
      const double jitter = paced ? std::uniform_real_distribution<double>(-0.024, 0.024)(random) : 0.0;
      const double now = 1.0 + k * period + jitter;  // under a quarter period: never held
      const std::uint64_t steps_before = replay.step_count();
      loop.received(now);
      const Answer a = p.sent == Sent::unreadable ? loop.fault(now, k)
                                                  : loop.reading(p.values.data(), p.values.size(), now, k);
      const bool past_limit = uninformed >= limit;
      const bool want_zero = fails(p) || (past_limit && !can_inform(p));
      const bool want_step = !fails(p) && (can_inform(p) || !past_limit);
      const bool got_zero = a.command != nullptr && is_zero(*a.command);
      const bool got_step = replay.step_count() == steps_before + 1;
      const bool ok = a.kind != Kind::held && a.command != nullptr && all_finite(*a.command) && got_zero == want_zero &&
                      got_step == want_step && replay.step_count() <= steps_before + 1 &&
                      (a.reason == Reason::none) == !want_zero;
      if (!ok) {
        ++mismatches;
        if (first_mismatch.empty()) {
          first_mismatch = "seed " + std::to_string(seed) + " trial " + std::to_string(trial) + " period " +
                           std::to_string(k) + " (limit " + std::to_string(limit) + ", " +
                           std::to_string(uninformed) + " uninformed before): sent kind " +
                           std::to_string(static_cast<int>(p.sent)) + ", zero " + std::to_string(got_zero) +
                           " want " + std::to_string(want_zero) + ", stepped " + std::to_string(got_step) +
                           " want " + std::to_string(want_step) + ", reason " + btr_safety::describe(a.reason);
        }
      }
      uninformed = !fails(p) && can_inform(p) ? 0 : uninformed + 1;
    }
  }
  expect(mismatches == 0, "blind periods over " + std::to_string(trials) + " random interleavings of all-missing, "
                          "weight-0-only, failing and informative readings: " + std::to_string(mismatches) +
                          " periods break the rule" + (first_mismatch.empty() ? "" : "; first: " + first_mismatch));
}

// The two bypasses of a counter reset by any reading: a failing reading between
// all-missing ones, and readings of a weight-0 sensor only.
void bypasses() {
  for (int variant = 0; variant < 2; ++variant) {
    btr::Model m = model();
    btr::Replay replay(m);
    ReplayLoop loop(replay, settings(5), 0.0);
    int zeros_after_limit = 0, moving_after_limit = 0, moving_before = 0;
    for (int k = 0; k < 60; ++k) {
      std::vector<double> obs = {nan, nan, nan};
      if (variant == 0 && k % 4 == 3) obs[0] = inf;  // fails
      if (variant == 1) obs[1] = 0.5;               // weight 0
      loop.received(k * 0.1);
      const Answer a = loop.reading(obs.data(), obs.size(), k * 0.1, k);
      if (k >= 5) (is_zero(*a.command) ? zeros_after_limit : moving_after_limit)++;
      if (k < 3) moving_before += !is_zero(*a.command);
    }
    expect(moving_before == 3, "the first blind periods are stepped with the replay's command");
    expect(moving_after_limit == 0 && zeros_after_limit == 55,
           std::string(variant == 0 ? "all-missing readings with a failing one every fourth period"
                                    : "readings of a weight-0 sensor only") +
               ": zero commands from the sixth period on (" + std::to_string(moving_after_limit) + " periods moving)");
    expect(loop.reason(6.0) == Reason::blind && loop.refused() > 0, "the loop reports blind and counts refusals");
    const std::vector<double> good = {0.5, nan, nan};
    loop.received(6.1);
    const Answer back = loop.reading(good.data(), good.size(), 6.1, 99);
    expect(back.kind == Kind::stepped && !is_zero(*back.command) && loop.reason(6.1) == Reason::none,
           "a reading that weighs on the update ends it");
  }
}

// ---- the other rules ----------------------------------------------------------

void rules() {
  btr::Model m = model();
  const std::vector<double> good = {0.2, 0.8, 0.5};
  {
    btr::Replay replay(m);
    Settings s = settings(0);
    s.sensor_timeout = 0.5;
    s.sources = 2;
    ReplayLoop loop(replay, s, 10.0);
    expect(loop.reason(10.1) == Reason::no_data && loop.idle(10.1) == Reason::no_data, "no data before any reading");
    loop.received(10.1, 0);
    Answer a = loop.reading(good.data(), 3, 10.1);
    expect(a.kind == Kind::not_stepped && a.reason == Reason::no_data && is_zero(*a.command) &&
               replay.step_count() == 0,
           "not stepped while one input is silent");
    expect(loop.reason(10.6) == Reason::stale && loop.idle(10.6) == Reason::stale,
           "an input silent for the timeout is stale");
    expect(loop.explain(Reason::stale, 10.6, {"scan", "imu"}) == "sensors stale: imu", "the stale input is named");
    loop.received(10.7, 1);
    loop.received(10.7, 0);
    a = loop.reading(good.data(), 3, 10.7);
    expect(a.kind == Kind::stepped && a.reason == Reason::none && !is_zero(*a.command) && replay.step_count() == 1,
           "stepped once every input is fresh");
    expect(!loop.idle(10.7), "no idle zero command while running");
    loop.set_running(false);
    a = loop.reading(good.data(), 3, 10.8);
    expect(a.kind == Kind::not_stepped && a.reason == Reason::paused && is_zero(*a.command) && loop.idle(10.8),
           "paused: zero commands, not stepped");
    loop.set_running(true);
    std::vector<double> bad = good;
    bad[2] = inf;
    a = loop.reading(bad.data(), 3, 10.9);
    expect(a.kind == Kind::failed && a.reason == Reason::error && a.new_error && is_zero(*a.command) &&
               loop.errors() == 1 && loop.last_error().find("btr_replay_step") == 0,
           "a failed step: zero command, the error kept");
    a = loop.reading(bad.data(), 3, 10.95);
    expect(a.kind == Kind::failed && !a.new_error, "the same error again is not new");
    a = loop.reading(good.data(), 3, 11.0);
    expect(a.kind == Kind::stepped && a.reason == Reason::none, "the next good step clears the error");
    a = loop.fault(11.05, 7);
    expect(a.kind == Kind::failed && a.reason == Reason::error && a.tag == 7 && is_zero(*a.command),
           "an unreadable reading: zero command with its tag");
  }
  {  // finished, with stop_on_finish
    btr::Replay replay(m);
    Settings s = settings(0);
    s.stop_on_finish = true;
    ReplayLoop loop(replay, s, 0.0);
    Answer a{};
    int k = 0;
    for (; k < 200 && !a.finished; ++k) {
      const std::vector<double> obs = {0.02 * k, nan, 0.5 + 0.01 * k};
      loop.received(k * 0.1);
      a = loop.reading(obs.data(), 3, k * 0.1);
    }
    expect(a.finished && a.reason == Reason::finished && is_zero(*a.command), "finished: zero command");
    const std::uint64_t steps = replay.step_count();
    loop.received(k * 0.1);
    a = loop.reading(good.data(), 3, k * 0.1);
    expect(a.kind == Kind::not_stepped && replay.step_count() == steps && a.reason == Reason::finished,
           "finished is latched: not stepped");
    expect(loop.reset() == BTR_OK && replay.step_count() == 0 && loop.reason(k * 0.1) == Reason::none,
           "reset: the replay starts again");
  }
  {  // the rate limit: a held reading, replaced, stepped by tick
    btr::Replay replay(m);
    ReplayLoop loop(replay, settings(0, 0.1), 0.0);
    loop.received(1.0);
    expect(loop.reading(good.data(), 3, 1.0, 1).kind == Kind::stepped, "the first reading is stepped");
    loop.received(1.01);
    expect(loop.reading(good.data(), 3, 1.01, 2).kind == Kind::held, "one 10 ms later is held");
    loop.received(1.02);
    const std::vector<double> later = {0.3, nan, 0.6};
    expect(loop.reading(later.data(), 3, 1.02, 3).kind == Kind::held && loop.replaced() == 1,
           "a later one replaces it");
    expect(!loop.tick(1.04), "not due before half a period");
    const auto a = loop.tick(1.05);
    expect(a && a->kind == Kind::stepped && a->tag == 3 && replay.step_count() == 2 && !loop.holding(),
           "stepped once due, the latest reading with its tag");
    expect(!loop.tick(1.5), "nothing held: nothing to answer");
  }
  {  // a held reading is forgotten when the sensors went stale
    btr::Replay replay(m);
    Settings s = settings(0, 0.1);
    s.sensor_timeout = 0.2;
    ReplayLoop loop(replay, s, 0.0);
    loop.received(1.0);
    loop.reading(good.data(), 3, 1.0);
    loop.received(1.01);
    loop.reading(good.data(), 3, 1.01);
    expect(!loop.tick(1.3) && !loop.holding() && replay.step_count() == 1, "stale: the held reading is dropped");
  }
  {  // idle zero commands before any reading, or not
    btr::Replay replay(m);
    Settings s = settings(0);
    s.zero_before_data = false;
    ReplayLoop loop(replay, s, 0.0);
    expect(!loop.idle(0.1), "zero_before_data off: no idle zero command before the first reading");
  }
  bool threw = false;
  try {
    btr::Replay replay(m);
    Settings s = settings(0);
    s.weights = {1.0};
    ReplayLoop loop(replay, s, 0.0);
  } catch (const std::invalid_argument &) {
    threw = true;
  }
  expect(threw, "weights that do not fit the sensors are refused");
}

// The weights the programs give the loop: the library's (btr_model_sensor_weight),
// as the demo-set file gives them; the recorders' channel reading refuses what
// the library refuses, naming the file.
void weights_from_file(const std::string &folder) {
  const std::string path = folder + "/btr_replay_loop_test.json";
  const char *channels =
      R"({"channels": [{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1, "weight": 0.25},
                        {"name": "m", "kind": "motor", "min": 0, "max": 1},
                        {"name": "b", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1, "weight": 0},
                        {"name": "c", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}],
          "demos": [{"sensors": [[0, 0, 0], [1, 1, 1]], "motors": [[0], [1]]}]})";
  std::ofstream(path) << channels;
  const btr::Model m = btr::Model::from_file(path);
  expect(m.sensor_weights() == std::vector<double>{0.25, 0.0, 1.0}, "weights in sensor order, 1 where none is given");
  expect(btr_demo_set::channels(path).sensors == std::vector<std::string>{"a", "b", "c"},
         "the recorders' channels in sensor order");
  std::ofstream(path) << R"({"channels": [{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1,
                                           "weight": -1}, {"name": "m", "kind": "motor", "min": 0, "max": 1}]})";
  bool named = false;
  try {
    btr_demo_set::channels(path);
  } catch (const std::runtime_error &e) {
    named = std::string(e.what()).find(path) == 0 && std::string(e.what()).find("weight") != std::string::npos;
  }
  expect(named, "a weight the library refuses is refused with the file and the library's message");
  std::remove(path.c_str());
}

// ---- the lost stop ---------------------------------------------------------

// A reading of demonstration 0 at sample t (the model above), and one no
// demonstration explains (s0 at its top, s2 at its bottom).
std::vector<double> on_path(int t) {
  const double x = 0.02 * t;
  return {x, 1.0 - x, 0.5 + 0.01 * t};
}
const std::vector<double> kOffPath = {1.0, nan, 0.0};

// The largest statistic of a replay without a threshold over demonstration 0's
// readings, and the statistic once the off-path reading has filled the window.
std::pair<double, double> statistics(const btr::Model &m) {
  btr::Replay replay(m);
  std::vector<double> command(2);
  double clean = -inf;
  for (int t = 0; t < 40; ++t) {
    replay.try_step(on_path(t).data(), 3, command.data(), 2);
    clean = std::max(clean, replay.lost_statistic());
  }
  for (int k = 0; k < 10; ++k) replay.try_step(kOffPath.data(), 3, command.data(), 2);
  return {clean, replay.lost_statistic()};
}

// The model with a threshold between what its own path and the off-path
// readings give (as a calibration would set it), and the settings that stop.
double calibrate(btr::Model &m) {
  const auto [clean, off] = statistics(m);
  expect(off > clean + 3.0, "the off-path reading is far more surprising than the path (" + std::to_string(clean) +
                                " against " + std::to_string(off) + " nats)");
  const double h = (clean + off) / 2.0;
  m.set_param("lost_threshold", h);
  return h;
}

// A reading as the programs hand it over: its input fresh, then stepped.
Answer feed(ReplayLoop &loop, const std::vector<double> &reading, double now) {
  loop.received(now);
  return loop.reading(reading.data(), reading.size(), now);
}

Settings stopping(double h) {
  Settings s = settings(0);
  s.stop_when_lost = true;
  s.lost_threshold = h;
  return s;
}

void lost_rules() {
  btr::Model m = model();
  const double h = calibrate(m);
  {
    btr::Replay replay(m);
    ReplayLoop loop(replay, stopping(h), 0.0);
    double t = 0.0;
    int k = 0;
    bool moving = true;
    for (; k < 10; ++k) {
      const Answer a = feed(loop, on_path(k), t += 0.1);
      moving = moving && a.reason == Reason::none && !is_zero(*a.command);
    }
    expect(moving && !replay.lost(), "on the demonstrated path: tracking, the replay's commands");
    int steps_to_lost = 0;
    Answer a{};
    do {
      a = feed(loop, kOffPath, t += 0.1);
      ++steps_to_lost;
    } while (!replay.lost() && steps_to_lost < 50);
    expect(replay.lost() && a.kind == Kind::stepped && a.reason == Reason::lost && is_zero(*a.command) &&
               loop.lost_stop() && loop.lost_stops() == 1,
           "the step that finds the replay lost is answered with a zero command (after " +
               std::to_string(steps_to_lost) + " off-path steps)");
    const std::string why = loop.explain(Reason::lost, t);
    expect(why.find("lost_threshold") != std::string::npos && why.find("still lost") != std::string::npos,
           "the reason names the threshold and the state: " + why);
    expect(!loop.resume_lost() && loop.lost_stop(), "no resuming while the detector reads lost");
    // Back on the path: the detector may read tracking again, the stop stays.
    bool zero = true;
    const std::uint64_t before = replay.step_count();
    for (int j = 0; j < 30; ++j) {
      const Answer b = feed(loop, on_path(k + j), t += 0.1);
      zero = zero && b.kind == Kind::stepped && b.reason == Reason::lost && is_zero(*b.command);
    }
    expect(zero && replay.step_count() == before + 30,
           "while stopped for being lost, readings are stepped and answered with zero commands");
    expect(!replay.lost(), "back on the path the detector reads tracking again");
    expect(loop.explain(Reason::lost, t).find("tracking again") != std::string::npos, "the reason says so");
    expect(loop.resume_lost() && !loop.lost_stop() && loop.reason(t) == Reason::none, "resume once tracking");
    const Answer c = feed(loop, on_path(k + 30), t += 0.1);
    expect(c.reason == Reason::none && !is_zero(*c.command), "the replay's commands again after resuming");
    // A reset lifts the stop too, and empties the detector's window.
    for (int j = 0; j < 20 && !loop.lost_stop(); ++j) feed(loop, kOffPath, t += 0.1);
    expect(loop.lost_stop() && loop.lost_stops() == 2, "found lost again");
    expect(loop.reset() == BTR_OK && !loop.lost_stop() && !replay.lost() && loop.reason(t) == Reason::none,
           "a reset lifts the stop");
    const Answer d = feed(loop, on_path(0), t += 0.1);
    expect(d.reason == Reason::none && !is_zero(*d.command), "the replay's commands after the reset");
  }
  {
    // Without stop_when_lost the detector reports, the robot is not stopped.
    btr::Replay replay(m);
    ReplayLoop loop(replay, settings(0), 0.0);
    bool moving = true;
    for (int j = 0; j < 20; ++j) {
      const Answer a = feed(loop, kOffPath, 0.1 * (j + 1));
      moving = moving && a.reason == Reason::none && !is_zero(*a.command);
    }
    expect(replay.lost() && moving && !loop.lost_stop(), "without stop_when_lost: found lost, still moving");
  }
  bool threw = false;
  try {
    btr::Replay replay(model());
    ReplayLoop loop(replay, stopping(nan), 0.0);
  } catch (const std::invalid_argument &e) {
    threw = std::string(e.what()).find("lost_threshold") != std::string::npos;
  }
  expect(threw, "stopping when lost without a calibration is refused, naming lost_threshold");
}

// The stop over random interleavings of on- and off-path readings, resumes and
// resets: the output is zero exactly while the stop holds, and the stop holds
// from a step that leaves the detector lost until a reset, or a resume while
// the detector reads tracking.
void lost_interleavings(std::uint64_t seed) {
  btr::Model m = model();
  const double h = calibrate(m);
  const int trials = 200;
  int mismatches = 0, stops = 0, resumes = 0;
  for (int trial = 0; trial < trials; ++trial) {
    std::mt19937_64 random(seed + static_cast<std::uint64_t>(trial));
    btr::Replay replay(m);
    ReplayLoop loop(replay, stopping(h), 0.0);
    bool held = false;
    int sample = 0;
    for (int period = 0; period < 60; ++period) {
      const double now = 0.1 * (period + 1);
      const unsigned roll = static_cast<unsigned>(random() % 20);
      if (roll == 0) {
        loop.reset();
        held = false;
        sample = 0;
        continue;
      }
      if (roll <= 2) {
        const bool tracking = !replay.lost(), was_held = held;
        const bool resumed = loop.resume_lost();
        if (held && tracking) held = false;
        resumes += was_held && !held ? 1 : 0;
        mismatches += resumed != !held;
        continue;
      }
      const bool off = roll <= 8;
      const std::vector<double> reading = off ? kOffPath : on_path(sample++ % 40);
      const Answer a = feed(loop, reading, now);
      if (replay.lost() && !held) {
        held = true;
        ++stops;
      }
      mismatches += (a.reason == Reason::lost) != held;
      mismatches += is_zero(*a.command) != held;
      mismatches += loop.lost_stop() != held;
    }
  }
  expect(mismatches == 0 && stops > trials && resumes > trials / 4,
         "the lost stop over " + std::to_string(trials) + " random interleavings of on- and off-path readings, " +
             "resumes and resets (" + std::to_string(stops) + " stops, " + std::to_string(resumes) + " lifted, " +
             std::to_string(mismatches) +
             " mismatches)");
}

}  // namespace

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "[FOLDER]",
                                     "Checks of the replay loop (btr_replay_loop.hpp): blind periods over random "
                                     "interleavings, rate, staleness, errors, pause, finish, the lost stop; the weights "
                                     "of a demo set (FOLDER, default the current one, receives a scratch file).",
                                     0, 1)) {
    return *status;
  }
  try {
    interleavings(btr_check::seed(1));
    bypasses();
    rules();
    weights_from_file(argc > 1 ? argv[1] : ".");
    lost_rules();
    lost_interleavings(btr_check::seed(1));
  } catch (const std::exception &e) {
    expect(false, std::string("unexpected exception: ") + e.what());
  }
  return btr_check::finish();
}
