// btr.hpp: header-only C++17 wrapper over the btr C interface (btr.h).
//
// Move-only RAII classes own the C handles; every failure throws btr::Error carrying
// the status code and the library's message, except Replay::try_step, which returns
// the status instead (for control loops: a failed step then allocates nothing).
// Nothing here needs the Rust toolchain: link against libbtr (CMake: find_package(btr)
// and btr::btr).
//
//   btr::Model model = btr::Model::from_file("demos.json");
//   btr::Replay replay(model);
//   std::vector<double> command;
//   bool finished = replay.step(observation, command);
//   btr_status status = replay.try_step(observation, command);  // no exception
#ifndef BTR_BTR_HPP
#define BTR_BTR_HPP

#include <btr.h>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace btr {

/// A failed library call: status() is the btr_status code, what() the message.
class Error : public std::runtime_error {
 public:
  Error(btr_status status, const std::string &message)
      : std::runtime_error(message), status_(status) {}
  btr_status status() const noexcept { return status_; }

 private:
  btr_status status_;
};

namespace detail {
/// Throws btr::Error for a negative status; returns the status otherwise.
inline btr_status check(btr_status status) {
  if (status < 0) {
    const char *message = btr_last_error();
    std::string text = message != nullptr && message[0] != '\0' ? message : btr_status_string(status);
    throw Error(status, text);
  }
  return status;
}
}  // namespace detail

/// Demonstrations, channels and parameters (owns a btr_model).
class Model {
 public:
  /// Loads a demo-set file (JSON, demonstrations inline or as CSV files beside it).
  static Model from_file(const std::string &path) {
    btr_model *model = nullptr;
    detail::check(btr_model_from_file(path.c_str(), &model));
    return Model(model);
  }

  /// Loads a demo-set file as from_file does, with its `file` demonstrations
  /// confined to the demo-set file's folder (btr_model_from_file_confined).
  static Model from_file_confined(const std::string &path) {
    btr_model *model = nullptr;
    detail::check(btr_model_from_file_confined(path.c_str(), &model));
    return Model(model);
  }

  /// Parses a demo-set JSON document.
  static Model from_json(const std::string &json) {
    btr_model *model = nullptr;
    detail::check(btr_model_from_json(json.data(), json.size(), &model));
    return Model(model);
  }

  /// A model without demonstrations from channel descriptions (default parameters).
  static Model from_channels(const std::vector<btr_channel> &channels) {
    btr_model *model = nullptr;
    detail::check(btr_model_new(channels.data(), channels.size(), &model));
    return Model(model);
  }

  Model(Model &&other) noexcept : model_(std::exchange(other.model_, nullptr)) {}
  Model &operator=(Model &&other) noexcept {
    if (this != &other) {
      btr_model_free(model_);
      model_ = std::exchange(other.model_, nullptr);
    }
    return *this;
  }
  Model(const Model &) = delete;
  Model &operator=(const Model &) = delete;
  ~Model() { btr_model_free(model_); }

  std::size_t sensor_count() const { return btr_model_sensor_count(model_); }
  std::size_t motor_count() const { return btr_model_motor_count(model_); }
  std::size_t demo_count() const { return btr_model_demo_count(model_); }
  /// Samples of demonstration `demo` (0 if there is no such demonstration).
  std::size_t demo_length(std::size_t demo) const { return btr_model_demo_length(model_, demo); }

  std::vector<std::string> sensor_names() const {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < sensor_count(); ++i) names.emplace_back(btr_model_sensor_name(model_, i));
    return names;
  }

  std::vector<std::string> motor_names() const {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < motor_count(); ++i) names.emplace_back(btr_model_motor_name(model_, i));
    return names;
  }

  /// Each sensor's weight (SPEC §2: the exponent on its likelihood, 0 = ignored), in
  /// channel order.
  std::vector<double> sensor_weights() const {
    std::vector<double> weights(sensor_count(), 0.0);
    for (std::size_t i = 0; i < weights.size(); ++i) detail::check(btr_model_sensor_weight(model_, i, &weights[i]));
    return weights;
  }

  /// Sets a numeric SPEC §8 parameter by name (e.g. "theta_tau"); NaN removes the
  /// optional "lost_threshold".
  void set_param(const std::string &name, double value) {
    detail::check(btr_model_set_param(model_, name.c_str(), value));
  }

  /// Sets a text SPEC §8 parameter by name (e.g. "observation_model", "cauchy").
  void set_param(const std::string &name, const std::string &value) {
    detail::check(btr_model_set_param_string(model_, name.c_str(), value.c_str()));
  }

  /// Reads a numeric parameter by name (NaN for an unset "lost_threshold").
  double param(const std::string &name) const {
    double value = 0.0;
    detail::check(btr_model_get_param(model_, name.c_str(), &value));
    return value;
  }

  /// Calibrates the lost detector from the demonstrations alone (SPEC §17): sets
  /// "lost_threshold" at the level "lost_level" of held-out runs would cross plus the
  /// closed-loop allowance ("lost_margin" nats per unit of sensor weight), and returns
  /// it. Replays every demonstration against the others once (0 threads: one per core).
  /// Throws btr::Error (nothing changed) with fewer than 2 demonstrations long enough.
  double calibrate(std::size_t threads = 0) {
    double threshold = 0.0;
    detail::check(btr_model_calibrate(model_, threads, &threshold));
    return threshold;
  }

  /// σ of every sensor channel (raw units), in the model's order.
  std::vector<double> sigmas() const {
    std::vector<double> values(sensor_count());
    for (std::size_t k = 0; k < values.size(); ++k) detail::check(btr_model_sensor_sigma(model_, k, &values[k]));
    return values;
  }

  /// Adds a demonstration: row-major samples x sensor_count() and samples x motor_count().
  void add_demo(const std::vector<double> &sensors_row_major, const std::vector<double> &motors_row_major,
                std::size_t samples) {
    if (sensors_row_major.size() != samples * sensor_count() || motors_row_major.size() != samples * motor_count()) {
      throw Error(BTR_ERROR_SIZE_MISMATCH, "btr::Model::add_demo: array sizes do not match samples x channels");
    }
    detail::check(btr_model_add_demo(model_, sensors_row_major.data(), motors_row_major.data(), samples));
  }

  /// The C handle (still owned by this object).
  const btr_model *get() const noexcept { return model_; }
  btr_model *get() noexcept { return model_; }

 private:
  explicit Model(btr_model *model) : model_(model) {}
  btr_model *model_;
};

/// One replay's tracking state (owns a btr_replay). It keeps its own reference to the
/// demonstrations: the Model may change or go away afterwards.
class Replay {
 public:
  explicit Replay(const Model &model) : replay_(nullptr) {
    detail::check(btr_replay_new(model.get(), &replay_));
  }

  Replay(Replay &&other) noexcept : replay_(std::exchange(other.replay_, nullptr)) {}
  Replay &operator=(Replay &&other) noexcept {
    if (this != &other) {
      btr_replay_free(replay_);
      replay_ = std::exchange(other.replay_, nullptr);
    }
    return *this;
  }
  Replay(const Replay &) = delete;
  Replay &operator=(const Replay &) = delete;
  ~Replay() { btr_replay_free(replay_); }

  /// One step: sensor_count() raw values (NaN = missing reading) in, the command written
  /// into `command` (resized to motor_count() if needed, so a reused vector allocates
  /// nothing). Returns true when the replay is finished.
  bool step(const std::vector<double> &observation, std::vector<double> &command) {
    command.resize(motor_count());
    return step(observation.data(), observation.size(), command.data(), command.size());
  }

  /// One step returning the command.
  std::vector<double> step(const std::vector<double> &observation) {
    std::vector<double> command;
    step(observation, command);
    return command;
  }

  /// One step on raw arrays (sizes must equal sensor_count() and motor_count()).
  bool step(const double *observation, std::size_t sensors, double *command, std::size_t motors) {
    return detail::check(try_step(observation, sensors, command, motors)) == BTR_FINISHED;
  }

  /// One step without exceptions, the shape of a robot's control loop: returns the C
  /// call's status, BTR_OK or BTR_FINISHED (the command written) or a negative error
  /// (btr_last_error() says why; the replay and `command` are left as they were).
  /// `command` must already hold motor_count() values: it is not resized, so neither a
  /// step nor a failed step allocates.
  btr_status try_step(const std::vector<double> &observation, std::vector<double> &command) noexcept {
    return try_step(observation.data(), observation.size(), command.data(), command.size());
  }

  /// One step on raw arrays without exceptions (as try_step above).
  btr_status try_step(const double *observation, std::size_t sensors, double *command, std::size_t motors) noexcept {
    return btr_replay_step(replay_, observation, sensors, command, motors);
  }

  bool finished() const { return btr_replay_finished(replay_) != 0; }
  double end_probability() const { return btr_replay_end_probability(replay_); }
  /// Surprise s_t of the last step, nats (SPEC §15; 0 before any step).
  double surprise() const { return btr_replay_surprise(replay_); }
  /// Whether the lost detector finds the replay lost (SPEC §16; never without a
  /// calibration, the parameter "lost_threshold"). A robot program stops on it.
  bool lost() const { return btr_replay_lost(replay_) != 0; }
  /// The detector's statistic: the mean surprise of the last "lost_window" steps.
  double lost_statistic() const { return btr_replay_lost_statistic(replay_); }
  std::size_t demo_count() const { return btr_replay_demo_count(replay_); }
  std::size_t sensor_count() const { return btr_replay_sensor_count(replay_); }
  std::size_t motor_count() const { return btr_replay_motor_count(replay_); }
  std::uint64_t step_count() const { return btr_replay_step_count(replay_); }

  /// p(I = i) for every demonstration.
  std::vector<double> trajectory_probabilities() const {
    std::vector<double> p(demo_count());
    detail::check(btr_replay_trajectory_probabilities(replay_, p.data(), p.size()));
    return p;
  }

  /// p(tau | I = demo), one value per sample of that demonstration.
  std::vector<double> time_distribution(std::size_t demo) const {
    std::vector<double> p(btr_replay_demo_length(replay_, demo));
    detail::check(btr_replay_time_distribution(replay_, demo, p.data(), p.size()));
    return p;
  }

  /// The most likely demonstration.
  std::size_t most_likely_demo() const { return most_likely().first; }

  /// The most likely demonstration and, in it, the most likely sample.
  std::pair<std::size_t, std::size_t> most_likely() const {
    std::size_t demo = 0;
    std::size_t sample = 0;
    detail::check(btr_replay_most_likely(replay_, &demo, &sample));
    return {demo, sample};
  }

  /// Back to the initial state.
  void reset() { detail::check(btr_replay_reset(replay_)); }

  /// The C handle (still owned by this object).
  const btr_replay *get() const noexcept { return replay_; }
  btr_replay *get() noexcept { return replay_; }

 private:
  btr_replay *replay_;
};

/// What tune() searches and for how long (btr_tune_options; 0 budgets: the default
/// evaluations, no time cap; `only` empty: every coordinate).
struct TuneOptions {
  double max_evaluations = 0.0;
  double max_seconds = 0.0;
  std::string only;
  std::uint64_t seed = 0;
  std::size_t threads = 0;
};

/// The leave-one-out score of the model's parameters (SPEC §14.2; lower is better).
inline btr_score score(const Model &model, std::size_t threads = 0) {
  btr_score out{};
  detail::check(btr_model_score(model.get(), threads, &out));
  return out;
}

/// Chooses θ_τ, θ_I, α and the sensors' σ from the model's demonstrations (SPEC §14)
/// and sets them in the model; throws btr::Error (the model unchanged) on failure.
inline btr_tune_result tune(Model &model, const TuneOptions &options = TuneOptions()) {
  btr_tune_options c{};
  detail::check(btr_tune_options_default(&c));
  c.max_evaluations = options.max_evaluations;
  c.max_seconds = options.max_seconds;
  c.only = options.only.empty() ? nullptr : options.only.c_str();
  c.seed = options.seed;
  c.threads = options.threads;
  btr_tune_result result{};
  detail::check(btr_model_tune(model.get(), &c, &result));
  return result;
}

/// The library version string, e.g. "0.2.0".
inline std::string version() { return btr_version(); }

/// What a parameter's value is: a real, a whole number, or one of a few words.
enum class ParamKind { real, integer, string };

/// One SPEC §8 parameter: its name (for Model::set_param / param) and its kind.
struct Parameter {
  std::string name;
  ParamKind kind;
};

/// Every SPEC §8 parameter of the library, in SPEC §8's order.
inline std::vector<Parameter> parameters() {
  std::vector<Parameter> list;
  const std::size_t count = btr_param_count();
  list.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    btr_param_type kind = BTR_PARAM_REAL;
    detail::check(btr_param_kind(i, &kind));
    ParamKind as = ParamKind::real;
    switch (kind) {
      case BTR_PARAM_REAL: as = ParamKind::real; break;
      case BTR_PARAM_INTEGER: as = ParamKind::integer; break;
      case BTR_PARAM_STRING: as = ParamKind::string; break;
      default:
        throw Error(BTR_ERROR_INVALID_ARGUMENT,
                    "btr::parameters: parameter " + std::string(btr_param_name(i)) + " has unknown kind " +
                        std::to_string(kind));
    }
    list.push_back(Parameter{btr_param_name(i), as});
  }
  return list;
}

}  // namespace btr

#endif  // BTR_BTR_HPP
