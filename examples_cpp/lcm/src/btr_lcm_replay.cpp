// btr-lcm-replay - replays recorded demonstrations on a robot that speaks LCM.
//
// Every btr.sensors_t message is one replay step: the program answers it with
// a btr.command_t and a btr.status_t carrying the sensors message's utime. The
// policy is the replay loop shared with the ROS node
// (examples_cpp/common/btr_replay_loop.hpp): a zero command is sent instead of
// the replayed one when the sensors are stale, when the replay has finished
// (unless --keep-going), when a step fails or a message cannot be decoded,
// and after --max-blind-steps periods in a row without a reading that informs
// the replay; while no sensors arrive, zero commands are repeated at 10 Hz
// (or faster for short timeouts) with the current time as utime. Sensors
// messages are stepped at most once per --min-period on average, with room
// for jitter: one that comes too soon is held and stepped when due, a later
// one replacing it. A btr.reset_t message restarts the replay from its
// initial state, as for a new run. With --stop-when-lost (on when the demo
// set has a lost_threshold), a step that finds the replay lost (SPEC §16) is
// answered with a zero command, and so is every message after it, until a
// btr.reset_t on the reset channel (the replay starts again) or one on the
// resume channel while the detector reads tracking again; the status says
// so. Each sensors message gets at most one command; a pattern that would
// make the program hear its own output is refused at start-up.
#include <btr/btr.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "btr/command_t.hpp"
#include "btr/reset_t.hpp"
#include "btr/sensors_t.hpp"
#include "btr/status_t.hpp"
#include "btr_guards.hpp"
#include "btr_replay_loop.hpp"
#include "channels.hpp"
#include "cli.hpp"
#include "wire.hpp"

namespace {

const char *const usage_text =
    "usage: btr-lcm-replay --demos PATH [--sensors CHANNEL] [--command CHANNEL]\n"
    "                      [--status CHANNEL] [--reset CHANNEL] [--timeout SECONDS] [--url URL]\n"
    "                      [--rate HZ] [--min-period SECONDS] [--max-blind-steps N] [--keep-going]\n"
    "                      [--stop-when-lost on|off] [--resume CHANNEL]\n"
    "\n"
    "  --demos PATH          demo-set JSON file (channels, parameters, demonstrations); its\n"
    "                        `file` demonstrations must lie in its folder\n"
    "  --sensors CHANNEL     btr.sensors_t input channel (default SENSORS); an LCM pattern\n"
    "                        (a regular expression of whole channel names) that must not\n"
    "                        match --command, --status or --reset\n"
    "  --command CHANNEL     btr.command_t output channel (default COMMAND)\n"
    "  --status CHANNEL      btr.status_t output channel (default BTR_STATUS)\n"
    "  --reset CHANNEL       btr.reset_t input channel: restart the replay (default BTR_RESET);\n"
    "                        a pattern too, that must not match the other channels\n"
    "  --timeout SECONDS     sensors older than this are stale: zero command (default 0.5)\n"
    "  --url URL             LCM provider URL (default: LCM_DEFAULT_URL or liblcm's default)\n"
    "  --rate HZ             the robot's sensor rate, the recording rate (default 10); sets the\n"
    "                        defaults of --min-period and --max-blind-steps\n"
    "  --min-period SECONDS  step at most once per this many seconds on average (steady clock),\n"
    "                        a message up to half of it early stepped at once (jitter); a\n"
    "                        sensors message that comes sooner is held and stepped when due, a\n"
    "                        later one replacing it (default 0.9/rate; 0 = no limit, e.g. for a\n"
    "                        simulator stepping faster than real time)\n"
    "  --max-blind-steps N   after N periods in a row without a reading that informs the replay\n"
    "                        (a finite value of a sensor of weight > 0, in a step that succeeded),\n"
    "                        send zero commands and stop stepping until such a reading returns\n"
    "                        (default: two seconds' worth at --rate; 0 = no limit)\n"
    "  --keep-going          keep sending the replayed command after the replay has finished\n"
    "  --stop-when-lost on|off  zero commands once the lost detector (SPEC §16) finds the replay\n"
    "                        lost, until a reset, or a resume once it reads tracking again\n"
    "                        (default: on when the demo set has a lost_threshold, its calibration)\n"
    "  --resume CHANNEL      btr.reset_t input channel: lift the lost stop once the detector reads\n"
    "                        tracking again, the replay going on where it is (default BTR_RESUME);\n"
    "                        a pattern, that must not match the other channels\n"
    "  --help                print this text\n";

// The default --min-period as a share of the sensor period, as the ROS node's:
// a sensor a tenth faster than --rate, or one whose clock drifts, is still
// stepped on every message.
constexpr double kPeriodShare = 0.9;

struct Options {
  std::string demos;
  std::string sensors = "SENSORS";
  std::string command = "COMMAND";
  std::string status = "BTR_STATUS";
  std::string reset = "BTR_RESET";
  std::string resume = "BTR_RESUME";
  std::string url;
  double timeout = 0.5;
  double rate = 10.0;
  std::optional<double> min_period;            // default kPeriodShare / rate
  std::optional<std::uint64_t> max_blind;      // default two seconds at rate
  bool keep_going = false;
  std::optional<bool> stop_when_lost;          // default: the demo set has a lost_threshold
};

Options parse_options(int argc, char **argv) {
  const std::vector<btr_lcm::OptionSpec> specs = {
      {"demos", true},  {"sensors", true}, {"command", true},    {"status", true},
      {"reset", true},  {"timeout", true}, {"url", true},        {"rate", true},
      {"min-period", true}, {"max-blind-steps", true}, {"keep-going", false}, {"stop-when-lost", true},
      {"resume", true}, {"help", false}};
  Options o;
  btr_lcm::parse_command_line(argc, argv, specs, [&](const std::string &name, const char *value) {
    if (name == "demos") o.demos = value;
    else if (name == "sensors") o.sensors = btr_lcm::channel_name("sensors", value);
    else if (name == "command") o.command = btr_lcm::channel_name("command", value);
    else if (name == "status") o.status = btr_lcm::channel_name("status", value);
    else if (name == "reset") o.reset = btr_lcm::channel_name("reset", value);
    else if (name == "timeout") o.timeout = btr_lcm::positive_number("timeout", value);
    else if (name == "url") o.url = value;
    else if (name == "rate") o.rate = btr_lcm::positive_number("rate", value);
    else if (name == "min-period") o.min_period = btr_lcm::non_negative_number("min-period", value);
    else if (name == "max-blind-steps") o.max_blind = btr_lcm::count_number("max-blind-steps", value);
    else if (name == "keep-going") o.keep_going = true;
    else if (name == "resume") o.resume = btr_lcm::channel_name("resume", value);
    else if (name == "stop-when-lost") {
      const std::string v = value;
      if (v != "on" && v != "off") throw btr_lcm::UsageError("--stop-when-lost takes on or off, got '" + v + "'");
      o.stop_when_lost = v == "on";
    }
    else if (name == "help") {
      std::cout << usage_text;
      std::exit(0);
    }
  });
  if (o.demos.empty()) throw btr_lcm::UsageError("--demos PATH is required");
  const std::pair<const char *, const std::string *> channels[] = {{"--sensors", &o.sensors},
                                                                   {"--command", &o.command},
                                                                   {"--status", &o.status},
                                                                   {"--reset", &o.reset},
                                                                   {"--resume", &o.resume}};
  constexpr std::size_t n = sizeof channels / sizeof channels[0];
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if (*channels[i].second == *channels[j].second)
        throw btr_lcm::UsageError(std::string(channels[i].first) + " and " + channels[j].first + " are both " +
                                  *channels[i].second + "; each channel carries one message type");
  // The inputs are patterns: none may hear the outputs, nor another input.
  for (std::size_t input : {0, 3, 4}) {
    for (std::size_t other = 0; other < n; ++other) {
      if (other == input) continue;
      const bool output = other == 1 || other == 2;
      btr_lcm::refuse_overlap(channels[input].first, *channels[input].second, channels[other].first,
                              *channels[other].second, output ? "hear its own output" : "hear the other input");
    }
  }
  if (!o.min_period) o.min_period = kPeriodShare / o.rate;
  if (!o.max_blind) o.max_blind = btr_guards::default_max_blind_steps(o.rate);
  return o;
}

btr_loop::Settings loop_settings(const Options &o, const btr::Model &model) {
  btr_loop::Settings s;
  s.sensor_timeout = o.timeout;
  s.stop_on_finish = !o.keep_going;
  s.min_period = *o.min_period;
  s.max_blind = *o.max_blind;
  // The weights say which readings inform the replay (--max-blind-steps).
  s.weights = model.sensor_weights();
  s.lost_threshold = model.param("lost_threshold");
  s.stop_when_lost = o.stop_when_lost.value_or(std::isfinite(s.lost_threshold));
  if (s.stop_when_lost && !std::isfinite(s.lost_threshold)) {
    throw std::runtime_error("--stop-when-lost on, but " + o.demos +
                             " has no lost_threshold (the lost detector's calibration: btr calibrate writes it)");
  }
  return s;
}

class Replayer {
 public:
  Replayer(lcm::LCM &lcm, const btr::Model &model, const Options &options)
      : lcm_(lcm),
        options_(options),
        replay_(model),
        loop_(replay_, loop_settings(options, model), btr_lcm::monotonic_seconds()),
        zero_period_(std::min(options.timeout / 4.0, 0.1)) {}

  // Handlers run inside liblcm's C code: nothing may throw out of them. The
  // raw bytes are decoded here, checked, never by liblcm's typed handlers.
  void on_sensors(const lcm::ReceiveBuffer *rbuf, const std::string &channel) {
    try {
      const double now = btr_lcm::monotonic_seconds();
      if (channel == options_.command || channel == options_.status) {
        // Refused at start-up already; a message of ours is never a reading.
        ++own_output_;
        return;
      }
      btr::sensors_t msg;
      std::string why;
      if (!btr_lcm::decode_vector(rbuf->data, rbuf->data_size, replay_.sensor_count(), "btr.sensors_t", msg, why)) {
        drop(why, btr_lcm::peek_utime<btr::sensors_t>(rbuf->data, rbuf->data_size, btr_lcm::wall_utime()), now);
        return;
      }
      loop_.received(now);
      const btr_loop::Answer a = loop_.reading(msg.values.data(), msg.values.size(), now, msg.utime);
      if (a.kind == btr_loop::Kind::held) {
        std::uint64_t left_out = 0;
        if (rate_log_.due(now, left_out)) {
          std::cerr << "btr-lcm-replay: sensors messages on " << options_.sensors << " come faster than one per "
                    << loop_.min_period() << " s (--min-period): the latest is stepped when due ("
                    << loop_.held() << " held so far)\n";
        }
        return;
      }
      answer(a, now);
    } catch (...) {
      emergency_stop("sensors message");
    }
  }

  // A new run: the replay starts again from its initial state and a finished
  // replay drives again. Stale-sensor and blind-period rules are unchanged
  // (they follow the sensors, not the run). While resets keep coming, the
  // replay stays at the start of the demonstrations: the robot repeats their
  // first commands. The log says so, at most once a second.
  void on_reset(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    try {
      const double now = btr_lcm::monotonic_seconds();
      btr::reset_t msg;
      std::string why;
      if (!btr_lcm::decode_reset(rbuf->data, rbuf->data_size, msg, why)) {
        drop_reset(why, now);
        return;
      }
      const btr_status status = loop_.reset();
      if (status < 0) {
        std::cerr << "btr-lcm-replay: reset on " << options_.reset << " failed: " << btr_last_error() << "\n";
        return;
      }
      ++resets_;
      std::uint64_t left_out = 0;
      if (reset_log_.due(now, left_out)) {
        std::cerr << "btr-lcm-replay: replay reset (" << options_.reset << " message, utime " << msg.utime << ")";
        if (left_out > 0) {
          std::cerr << " and " << left_out << " more resets since the last report: while they keep coming, the "
                    << "replay stays at the start of the demonstrations";
        }
        std::cerr << "\n";
      }
    } catch (...) {
      std::cerr << "btr-lcm-replay: reset on " << options_.reset << " failed\n";
    }
  }

  // The lost stop lifted, if the detector reads tracking again: the replay
  // goes on from where it is. Refused (and logged) while it still reads lost.
  void on_resume(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    try {
      const double now = btr_lcm::monotonic_seconds();
      btr::reset_t msg;
      std::string why;
      if (!btr_lcm::decode_reset(rbuf->data, rbuf->data_size, msg, why)) {
        drop_reset(why, now);
        return;
      }
      const bool was_stopped = loop_.lost_stop();
      if (!loop_.resume_lost()) {
        std::cerr << "btr-lcm-replay: resume on " << options_.resume << " refused, still "
                  << loop_.explain(btr_loop::Reason::lost, now) << "; a reset on " << options_.reset
                  << " starts the replay again\n";
      } else if (was_stopped) {
        std::cerr << "btr-lcm-replay: resumed (" << options_.resume << "): the lost detector reads tracking again\n";
      }
    } catch (...) {
      std::cerr << "btr-lcm-replay: resume on " << options_.resume << " failed\n";
    }
  }

  // Called between messages: steps a held message once due, and keeps the
  // robot stopped while sensors are missing.
  void tick() {
    const double now = btr_lcm::monotonic_seconds();
    if (const std::optional<btr_loop::Answer> a = loop_.tick(now)) answer(*a, now);
    if (const std::optional<btr_loop::Reason> r = loop_.idle(now); r && now - last_zero_ >= zero_period_) {
      note(*r, now);
      send_command(btr_lcm::wall_utime(), loop_.zeros(), now);
    }
  }

  // On exit the robot is always left with a zero command.
  void send_stop() {
    try {
      const double now = btr_lcm::monotonic_seconds();
      note(btr_loop::Reason::shutdown, now);
      send_command(btr_lcm::wall_utime(), loop_.zeros(), now);
    } catch (...) {
      std::cerr << "btr-lcm-replay: could not send the final zero command\n";
    }
  }

  // What was dropped or held back, for the exit message.
  std::string counts() const {
    std::string text = std::to_string(dropped_) + " undecodable messages dropped, " + std::to_string(loop_.held()) +
                       " sensors messages held by --min-period (" + std::to_string(loop_.replaced()) +
                       " of them replaced by a later one), " + std::to_string(loop_.refused()) +
                       " blind steps refused, " + std::to_string(resets_) + " resets";
    text += ", " + std::to_string(loop_.lost_stops()) + " stops for being lost";
    if (own_output_ > 0) text += ", " + std::to_string(own_output_) + " of its own messages ignored";
    return text;
  }

  // How often tick() must run: for the zero commands, and for held messages.
  double tick_period() const {
    if (loop_.min_period() == 0.0) return zero_period_;
    return std::min(zero_period_, std::max(loop_.min_period() / 4.0, 0.002));
  }

 private:
  // Sends the loop's answer to one sensors message: its command, and a status
  // unless the step failed.
  void answer(const btr_loop::Answer &a, double now) {
    if (a.kind == btr_loop::Kind::failed && a.new_error) {
      std::cerr << "btr-lcm-replay: step on " << options_.sensors << " message (utime " << a.tag
                << ") failed: " << loop_.last_error() << "\n";
    }
    note(a.reason, now);
    send_command(a.tag, *a.command, now);
    if (a.kind != btr_loop::Kind::failed) send_status(a.tag);
  }

  // A sensors message that cannot be decoded: dropped, logged (at most once a
  // second) and answered with a zero command, as a failed step.
  void drop(const std::string &why, std::int64_t utime, double now) {
    ++dropped_;
    std::uint64_t left_out = 0;
    if (drop_log_.due(now, left_out)) {
      std::cerr << "btr-lcm-replay: dropped a message on " << options_.sensors << ": " << why;
      if (left_out > 0) std::cerr << " (and " << left_out << " more since the last report)";
      std::cerr << "; sending a zero command\n";
    }
    const btr_loop::Answer a = loop_.fault(now, utime);
    note(a.reason, now);
    send_command(a.tag, *a.command, now);
  }

  void drop_reset(const std::string &why, double now) {
    ++dropped_;
    std::uint64_t left_out = 0;
    if (drop_log_.due(now, left_out)) {
      std::cerr << "btr-lcm-replay: dropped a message on " << options_.reset << ": " << why;
      if (left_out > 0) std::cerr << " (and " << left_out << " more since the last report)";
      std::cerr << "; the replay is not reset\n";
    }
  }

  // Anything unexpected inside a handler: the robot is stopped, the program goes on.
  void emergency_stop(const char *what) {
    std::cerr << "btr-lcm-replay: unexpected failure while handling a " << what << "; sending a zero command\n";
    try {
      const double now = btr_lcm::monotonic_seconds();
      const btr_loop::Answer a = loop_.fault(now, btr_lcm::wall_utime());
      note(a.reason, now);
      send_command(a.tag, *a.command, now);
    } catch (...) {
      std::cerr << "btr-lcm-replay: could not send the zero command\n";
    }
  }

  // Logs changes of the zero-command reason.
  void note(btr_loop::Reason reason, double now) {
    if (reason == reason_) return;
    reason_ = reason;
    if (reason == btr_loop::Reason::none) {
      std::cerr << "btr-lcm-replay: running\n";
    } else if (reason == btr_loop::Reason::lost) {
      std::cerr << "btr-lcm-replay: " << loop_.explain(reason, now) << ": sending zero commands until a reset on "
                << options_.reset << ", or a resume on " << options_.resume << " once tracking again\n";
    } else {
      std::cerr << "btr-lcm-replay: " << loop_.explain(reason, now, {options_.sensors}, "--max-blind-steps")
                << ": sending zero commands\n";
    }
  }

  void send_command(std::int64_t utime, const std::vector<double> &values, double now) {
    btr::command_t msg;
    msg.utime = utime;
    msg.count = static_cast<std::int32_t>(values.size());
    msg.values = values;
    if (&values == &loop_.zeros()) last_zero_ = now;
    lcm_.publish(options_.command, &msg);
  }

  void send_status(std::int64_t utime) {
    btr::status_t msg;
    msg.utime = utime;
    msg.step = static_cast<std::int64_t>(replay_.step_count()) - 1;  // index of the last step
    msg.finished = replay_.finished();
    msg.end_probability = replay_.end_probability();
    std::size_t demo = 0, sample = 0;
    msg.likely_demo = btr_replay_most_likely(replay_.get(), &demo, &sample) == BTR_OK
                          ? static_cast<std::int32_t>(demo)
                          : -1;
    msg.surprise = replay_.surprise();
    msg.lost_statistic = replay_.lost_statistic();
    msg.lost = replay_.lost();
    msg.stopped_lost = loop_.lost_stop();
    if (msg.lost != last_lost_) {
      last_lost_ = msg.lost;
      if (!loop_.stop_when_lost() && msg.lost) {
        std::cerr << "btr-lcm-replay: the replay is lost (mean surprise " << msg.lost_statistic
                  << " above lost_threshold " << loop_.lost_threshold()
                  << "), and --stop-when-lost is off: still sending its commands\n";
      } else if (!msg.lost) {
        std::cerr << "btr-lcm-replay: the lost detector reads tracking again\n";
      }
    }
    lcm_.publish(options_.status, &msg);
  }

  lcm::LCM &lcm_;
  const Options &options_;
  btr::Replay replay_;
  btr_loop::ReplayLoop loop_;
  double zero_period_;
  double last_zero_ = -1e300;
  btr_loop::Reason reason_ = btr_loop::Reason::none;  // why the last command was zero
  bool last_lost_ = false;                            // the detector's state in the last status
  std::uint64_t dropped_ = 0, resets_ = 0, own_output_ = 0;
  btr_guards::Throttle drop_log_{1.0}, rate_log_{5.0}, reset_log_{1.0};
};

int run(const Options &options) {
  btr::Model model = [&] {
    try {
      // Its `file` entries may not make the program read files outside the
      // demo set's folder.
      return btr::Model::from_file_confined(options.demos);
    } catch (const btr::Error &e) {
      throw std::runtime_error(std::string("cannot load demo set: ") + e.what());
    }
  }();
  if (model.demo_count() == 0) throw std::runtime_error(options.demos + ": the demo set has no demonstrations");

  lcm::LCM lcm(options.url);
  if (!lcm.good()) {
    throw std::runtime_error("cannot open LCM (url '" + (options.url.empty() ? "default" : options.url) +
                             "'); is there a multicast route (224.0.0.0/4)?");
  }
  Replayer node(lcm, model, options);
  lcm.subscribe(options.sensors, &Replayer::on_sensors, &node);
  lcm.subscribe(options.reset, &Replayer::on_reset, &node);
  lcm.subscribe(options.resume, &Replayer::on_resume, &node);
  btr_lcm::install_stop_handlers();
  std::cerr << "btr-lcm-replay: " << model.demo_count() << " demonstrations, " << model.sensor_count()
            << " sensors, " << model.motor_count() << " motors; listening on " << options.sensors
            << " (reset: " << options.reset << ", resume: " << options.resume << ")"
            << (model.param("lost_threshold") == model.param("lost_threshold")
                    ? std::string("; lost_threshold ") + std::to_string(model.param("lost_threshold"))
                    : std::string("; no lost_threshold"))
            << "\n";

  const int wait_ms = std::max(1, static_cast<int>(node.tick_period() * 1000.0 / 2.0));
  int status = 0;
  try {
    while (!btr_lcm::stop_requested) {
      if (lcm.handleTimeout(wait_ms) < 0 && !btr_lcm::stop_requested) {
        std::cerr << "btr-lcm-replay: LCM receive failed\n";
        status = 1;
        break;
      }
      node.tick();
    }
  } catch (...) {  // whatever ends the loop, the robot is left stopped
    node.send_stop();
    std::cerr << "btr-lcm-replay: " << node.counts() << "\n";
    throw;
  }
  node.send_stop();
  std::cerr << "btr-lcm-replay: " << node.counts() << "\n";
  return status;
}

}  // namespace

int main(int argc, char **argv) {
  try {
    return run(parse_options(argc, argv));
  } catch (const btr_lcm::UsageError &e) {
    std::cerr << "btr-lcm-replay: " << e.what() << "\n\n" << usage_text;
    return 2;
  } catch (const std::exception &e) {
    std::cerr << "btr-lcm-replay: " << e.what() << "\n";
    return 1;
  } catch (...) {
    std::cerr << "btr-lcm-replay: unexpected failure\n";
    return 1;
  }
}
