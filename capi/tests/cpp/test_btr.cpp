// C++ tests of the header-only wrapper <btr/btr.hpp>: RAII and moves, exceptions with
// status and message, and every golden case through btr::Replay.
// Usage: test_btr_cpp CASES.txt   (written by capi/tests/c/golden_to_text.py)
#include <btr/btr.hpp>

#include "btr_check.hpp"

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace {

#define CHECK(cond) btr_check::expect((cond), #cond)

bool close_to(double got, double want) { return std::fabs(got - want) <= 1e-9 + 1e-6 * std::fabs(want); }

template <typename F>
btr_status status_of(F &&f) {
  try {
    f();
  } catch (const btr::Error &e) {
    if (std::string(e.what()).empty()) return 0;
    return e.status();
  }
  return BTR_OK;
}

static_assert(!std::is_copy_constructible<btr::Model>::value, "Model is move-only");
static_assert(!std::is_copy_assignable<btr::Replay>::value, "Replay is move-only");
static_assert(std::is_nothrow_move_constructible<btr::Replay>::value, "Replay moves cheaply");

btr::Model small_model() {
  auto model = btr::Model::from_channels({
      {"left", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
      {"right", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
      {"speed", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0},
  });
  model.add_demo({0.1, 0.9, 0.2, 0.8, 0.3, 0.7}, {1.0, 0.5, 0.0}, 3);
  model.add_demo({0.9, 0.1, 0.8, 0.2, 0.7, 0.3}, {-1.0, -0.5, 0.0}, 3);
  return model;
}

void test_wrapper() {
  CHECK(!btr::version().empty());
  btr::Model model = small_model();
  CHECK(model.demo_count() == 2);
  CHECK(model.demo_length(0) == 3 && model.demo_length(1) == 3 && model.demo_length(2) == 0);
  CHECK((model.sensor_names() == std::vector<std::string>{"left", "right"}));
  CHECK((model.motor_names() == std::vector<std::string>{"speed"}));
  CHECK((model.sensor_weights() == std::vector<double>{1.0, 1.0}));
  {
    btr::Model weighted = btr::Model::from_channels({{"a", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 0.5},
                                                     {"b", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 0.0},
                                                     {"m", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0}});
    CHECK((weighted.sensor_weights() == std::vector<double>{0.5, 0.0}));
  }
  model.set_param("theta_tau", 0.4);
  CHECK(model.param("theta_tau") == 0.4);
  model.set_param("observation_model", std::string("cauchy"));
  // Every parameter listed is one the model takes, as its kind says: a number is read
  // back and set to itself, a word is refused as a number.
  const std::vector<btr::Parameter> parameters = btr::parameters();
  CHECK(parameters.size() == btr_param_count() && parameters.size() >= 12);
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    const btr::Parameter &p = parameters[i];
    for (std::size_t j = 0; j < i; ++j) CHECK(parameters[j].name != p.name);
    if (p.kind == btr::ParamKind::string) {
      CHECK(status_of([&] { model.param(p.name); }) == BTR_ERROR_INVALID_ARGUMENT);
    } else {
      // an optional parameter left unset reads NaN, and setting NaN leaves it unset
      const double value = model.param(p.name);
      model.set_param(p.name, value);
      CHECK(model.param(p.name) == value || (std::isnan(value) && std::isnan(model.param(p.name))));
      if (p.kind == btr::ParamKind::integer) CHECK(value == static_cast<double>(static_cast<long long>(value)));
    }
  }
  CHECK(parameters.front().name == "theta_tau" && parameters.front().kind == btr::ParamKind::real);
  CHECK(parameters.back().name == "lost_margin" && parameters.back().kind == btr::ParamKind::real);
  bool threads_listed = false;
  for (const btr::Parameter &p : parameters) {
    if (p.name == "threads") threads_listed = p.kind == btr::ParamKind::integer;
  }
  CHECK(threads_listed);
  CHECK(status_of([&] { model.set_param("alpha", 3.0); }) == BTR_ERROR_INVALID_ARGUMENT);
  CHECK(status_of([&] { model.add_demo({0.1}, {0.0}, 1); }) == BTR_ERROR_SIZE_MISMATCH);
  CHECK(status_of([] { btr::Model::from_file("/nonexistent.json"); }) == BTR_ERROR_IO);
  try {
    btr::Model::from_file("/nonexistent.json");
  } catch (const btr::Error &e) {
    CHECK(std::string(e.what()).find("/nonexistent.json") != std::string::npos);
  }

  btr::Replay replay(model);
  btr::Model moved = std::move(model);  // the replay does not depend on the model object
  CHECK(moved.demo_count() == 2);
  std::vector<double> command;
  bool finished = replay.step({0.1, 0.9}, command);
  CHECK(command.size() == 1);
  CHECK(finished == replay.finished() && finished == (replay.end_probability() > 0.9));
  const double *data = command.data();
  replay.step({0.2, 0.8}, command);
  CHECK(command.data() == data);  // a reused command vector is not reallocated
  CHECK(replay.step_count() == 2);
  auto p = replay.trajectory_probabilities();
  CHECK(p.size() == 2 && p[0] > 0.9);
  CHECK(replay.most_likely_demo() == 0);
  auto tau = replay.time_distribution(0);
  CHECK(tau.size() == 3);
  CHECK(status_of([&] { replay.step({0.1}); }) == BTR_ERROR_SIZE_MISMATCH);
  CHECK(status_of([&] { replay.step({INFINITY, 0.5}); }) == BTR_ERROR_INVALID_ARGUMENT);
  CHECK(replay.step_count() == 2);

  // The surprise and the lost detector (SPEC §15, §16).
  CHECK(std::isnan(moved.param("lost_threshold")));
  CHECK(replay.surprise() < 0.0 && !replay.lost());
  moved.set_param("lost_threshold", 3.0);
  moved.set_param("lost_window", 2.0);
  CHECK(status_of([&] { moved.set_param("lost_level", 0.0); }) == BTR_ERROR_INVALID_ARGUMENT);
  btr::Replay watched(moved);
  watched.step({0.1, 0.9});
  CHECK(!watched.lost());
  watched.step({0.0, 0.0});
  watched.step({0.0, 0.0});
  CHECK(watched.lost() && watched.surprise() > 3.0 && watched.lost_statistic() > 3.0);
  watched.reset();
  CHECK(!watched.lost() && watched.surprise() == 0.0 && watched.lost_statistic() == 0.0);

  // The calibration (SPEC §17): 2 demonstrations of 3 samples fill no window of 5.
  moved.set_param("lost_window", 5.0);
  CHECK(status_of([&] { moved.calibrate(1); }) == BTR_ERROR_NO_DEMONSTRATIONS);
  CHECK(moved.param("lost_threshold") == 3.0);  // unchanged by the failure
  moved.set_param("lost_window", 1.0);
  double h = moved.calibrate();
  CHECK(std::isfinite(h) && moved.param("lost_threshold") == h);

  btr::Replay other = std::move(replay);
  CHECK(other.step_count() == 2);
  other.reset();
  CHECK(other.step_count() == 0);
  CHECK(status_of([&] { btr::Replay none(btr::Model::from_json(R"({"channels": [
      {"name": "s", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
      {"name": "m", "kind": "motor", "min": 0, "max": 1}]})")); }) == BTR_ERROR_NO_DEMONSTRATIONS);
}

/// btr::score and btr::tune: three runs along one path at three speeds; the tuner's
/// result is set in the model, never scores worse than the start, follows the seed on
/// any thread count, and a refusal throws and changes nothing.
btr::Model three_runs() {
  auto model = btr::Model::from_json(R"({"channels": [
      {"name": "a", "kind": "sensor", "min": -1.5, "max": 1.5, "sigma": 0.4},
      {"name": "b", "kind": "sensor", "min": -1.5, "max": 1.5, "sigma": 0.4},
      {"name": "speed", "kind": "motor", "min": -1, "max": 1}], "demos": []})");
  for (double speed : {0.9, 1.0, 1.1}) {
    std::vector<double> sensors, motors;
    for (int t = 0; t < 40; ++t) {
      double s = t * speed / 40.0 * 6.283185307179586;
      sensors.push_back(std::sin(s));
      sensors.push_back(std::cos(2.0 * s));
      motors.push_back(std::sin(1.5 * s));
    }
    model.add_demo(sensors, motors, 40);
  }
  return model;
}

void test_tuner() {
  auto model = three_runs();
  btr_score start = btr::score(model);
  CHECK(start.folds == 3);
  const auto sigmas = model.sigmas();
  const double theta_tau = model.param("theta_tau");
  btr::TuneOptions bad;
  bad.only = "theta_tua";
  CHECK(status_of([&] { btr::tune(model, bad); }) == BTR_ERROR_INVALID_ARGUMENT);
  CHECK(model.sigmas() == sigmas && model.param("theta_tau") == theta_tau);
  btr::TuneOptions options;
  options.max_evaluations = 20;
  options.threads = 1;
  btr_tune_result result = btr::tune(model, options);
  CHECK(result.start.value == start.value);
  CHECK(result.chosen.value <= result.start.value);
  CHECK(result.evaluations <= 20.0 + 1e-9);
  CHECK(btr::score(model).value == result.chosen.value);
  auto other = three_runs();
  options.threads = 2;
  btr_tune_result again = btr::tune(other, options);
  CHECK(again.chosen.value == result.chosen.value && again.points == result.points);
  CHECK(other.sigmas() == model.sigmas() && other.param("alpha") == model.param("alpha"));
  auto one = btr::Model::from_json(R"({"channels": [
      {"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
      {"name": "m", "kind": "motor", "min": 0, "max": 1}],
      "demos": [{"sensors": [[0.1], [0.2], [0.3]], "motors": [[0], [0], [0]]}]})");
  CHECK(status_of([&] { btr::score(one); }) == BTR_ERROR_NO_DEMONSTRATIONS);
}

void test_golden(const char *listing) {
  std::ifstream list(listing);
  std::string json_path, steps_path;
  int cases = 0;
  while (list >> json_path >> steps_path) {
    ++cases;
    auto model = btr::Model::from_file(json_path);
    btr::Replay replay(model);
    std::ifstream steps(steps_path);
    std::string line;
    int step = 0, mismatches = 0;
    std::vector<double> command;
    while (std::getline(steps, line)) {
      std::istringstream in(line);
      std::size_t ns = 0, n = 0, m = 0;
      in >> ns;
      std::vector<double> obs(ns);
      for (auto &v : obs) {
        std::string field;
        in >> field;
        v = std::strtod(field.c_str(), nullptr);
      }
      int finished = 0;
      double p_end = 0.0;
      in >> finished >> p_end >> n;
      std::vector<double> p_want(n);
      for (auto &v : p_want) in >> v;
      in >> m;
      std::vector<double> cmd_want(m);
      for (auto &v : cmd_want) in >> v;
      bool got_finished = replay.step(obs, command);
      bool ok = got_finished == (finished != 0) && close_to(replay.end_probability(), p_end);
      auto p = replay.trajectory_probabilities();
      for (std::size_t i = 0; ok && i < n; ++i) ok = close_to(p[i], p_want[i]);
      for (std::size_t i = 0; ok && i < m; ++i) ok = close_to(command[i], cmd_want[i]);
      if (!ok) {
        ++mismatches;
        std::cerr << json_path << " step " << step << ": mismatch\n";
      }
      ++step;
    }
    CHECK(step > 0);
    CHECK(mismatches == 0);
  }
  std::cout << "golden cases replayed: " << cases << "\n";
  CHECK(cases > 0);
}

}  // namespace

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "CASES.txt",
                                     "Checks of the C++ wrapper btr/btr.hpp and every golden case through it.", 1)) {
    return *status;
  }
  try {
    test_wrapper();
    test_tuner();
    test_golden(argv[1]);
  } catch (const std::exception &e) {
    btr_check::expect(false, std::string("unexpected exception: ") + e.what());
  }
  return btr_check::finish();
}
