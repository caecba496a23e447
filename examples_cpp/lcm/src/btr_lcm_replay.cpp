// btr-lcm-replay - replays recorded demonstrations on a robot that speaks LCM.
//
// Every btr.sensors_t message is one replay step: the program answers it with
// a btr.command_t and a btr.status_t carrying the sensors message's utime.
// A zero command is sent instead of the replayed one when the sensors are
// stale, when the replay has finished (unless --keep-going), when a library
// call fails, when a message cannot be decoded, and when every reading has
// been missing for more than --max-blind-steps steps; while no sensors arrive,
// zero commands are repeated at 10 Hz (or faster for short timeouts) with the
// current time as utime. Sensors messages closer together than --min-period
// are coalesced: the latest is stepped once the period has passed. A
// btr.reset_t message restarts the replay from its initial state, as for a
// new run.
#include <btr/btr.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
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
#include "btr_safety.hpp"
#include "cli.hpp"
#include "wire.hpp"

namespace {

const char *const usage_text =
    "usage: btr-lcm-replay --demos PATH [--sensors CHANNEL] [--command CHANNEL]\n"
    "                      [--status CHANNEL] [--reset CHANNEL] [--timeout SECONDS] [--url URL]\n"
    "                      [--rate HZ] [--min-period SECONDS] [--max-blind-steps N] [--keep-going]\n"
    "\n"
    "  --demos PATH          demo-set JSON file (channels, parameters, demonstrations)\n"
    "  --sensors CHANNEL     btr.sensors_t input channel (default SENSORS)\n"
    "  --command CHANNEL     btr.command_t output channel (default COMMAND)\n"
    "  --status CHANNEL      btr.status_t output channel (default BTR_STATUS)\n"
    "  --reset CHANNEL       btr.reset_t input channel: restart the replay (default BTR_RESET)\n"
    "  --timeout SECONDS     sensors older than this are stale: zero command (default 0.5)\n"
    "  --url URL             LCM provider URL (default: LCM_DEFAULT_URL or liblcm's default)\n"
    "  --rate HZ             the robot's sensor rate, the recording rate (default 10); sets the\n"
    "                        defaults of --min-period and --max-blind-steps\n"
    "  --min-period SECONDS  step at most once per this many seconds (steady clock); a sensors\n"
    "                        message that comes sooner is held and stepped when the period has\n"
    "                        passed, a later one replacing it (default 1/rate; 0 = no limit,\n"
    "                        e.g. for a simulator stepping faster than real time)\n"
    "  --max-blind-steps N   after N steps in a row with every reading missing, send zero\n"
    "                        commands and stop stepping until a reading returns (default: two\n"
    "                        seconds' worth at --rate; 0 = no limit)\n"
    "  --keep-going          keep sending the replayed command after the replay has finished\n"
    "  --help                print this text\n";

struct Options {
  std::string demos;
  std::string sensors = "SENSORS";
  std::string command = "COMMAND";
  std::string status = "BTR_STATUS";
  std::string reset = "BTR_RESET";
  std::string url;
  double timeout = 0.5;
  double rate = 10.0;
  std::optional<double> min_period;            // default 1 / rate
  std::optional<std::uint64_t> max_blind;      // default two seconds at rate
  bool keep_going = false;
};

Options parse_options(int argc, char **argv) {
  const std::vector<btr_lcm::OptionSpec> specs = {
      {"demos", true},  {"sensors", true}, {"command", true},    {"status", true},
      {"reset", true},  {"timeout", true}, {"url", true},        {"rate", true},
      {"min-period", true}, {"max-blind-steps", true}, {"keep-going", false}, {"help", false}};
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
    else if (name == "help") {
      std::cout << usage_text;
      std::exit(0);
    }
  });
  if (o.demos.empty()) throw btr_lcm::UsageError("--demos PATH is required");
  const std::pair<const char *, const std::string *> channels[] = {
      {"--sensors", &o.sensors}, {"--command", &o.command}, {"--status", &o.status}, {"--reset", &o.reset}};
  for (std::size_t i = 0; i < 4; ++i)
    for (std::size_t j = i + 1; j < 4; ++j)
      if (*channels[i].second == *channels[j].second)
        throw btr_lcm::UsageError(std::string(channels[i].first) + " and " + channels[j].first + " are both " +
                                  *channels[i].second + "; each channel carries one message type");
  if (!o.min_period) o.min_period = 1.0 / o.rate;
  if (!o.max_blind) o.max_blind = btr_guards::default_max_blind_steps(o.rate);
  return o;
}

class ReplayNode {
 public:
  ReplayNode(lcm::LCM &lcm, const btr::Model &model, const Options &options)
      : lcm_(lcm),
        options_(options),
        replay_(model),
        monitor_(options.timeout, !options.keep_going, 1, btr_lcm::monotonic_seconds()),
        limiter_(*options.min_period),
        blind_(*options.max_blind),
        zero_period_(std::min(options.timeout / 4.0, 0.1)) {}

  // Handlers run inside liblcm's C code: nothing may throw out of them. The
  // raw bytes are decoded here, checked, never by liblcm's typed handlers.
  void on_sensors(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    try {
      const double now = btr_lcm::monotonic_seconds();
      btr::sensors_t msg;
      std::string why;
      if (!btr_lcm::decode_vector(rbuf->data, rbuf->data_size, replay_.sensor_count(), "btr.sensors_t", msg, why)) {
        drop(why, btr_lcm::peek_utime<btr::sensors_t>(rbuf->data, rbuf->data_size, btr_lcm::wall_utime()), now);
        return;
      }
      monitor_.sensors_received(now);
      if (!limiter_.allows(now)) {
        limiter_.hold();
        pending_ = std::move(msg);
        std::uint64_t left_out = 0;
        if (rate_log_.due(now, left_out)) {
          std::cerr << "btr-lcm-replay: sensors messages on " << options_.sensors << " come faster than one per "
                    << limiter_.min_period() << " s (--min-period): the latest is stepped when the period has "
                    << "passed (" << limiter_.held() << " held so far)\n";
        }
        return;
      }
      answer(msg, now);
    } catch (...) {
      emergency_stop("sensors message");
    }
  }

  // A new run: the replay starts again from its initial state and a finished
  // replay drives again. Stale-sensor rules are unchanged (they follow the
  // sensors, not the run).
  void on_reset(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    try {
      btr::reset_t msg;
      std::string why;
      if (!btr_lcm::decode_reset(rbuf->data, rbuf->data_size, msg, why)) {
        drop_reset(why, btr_lcm::monotonic_seconds());
        return;
      }
      replay_.reset();
      monitor_.reset();
      last_error_.clear();
      std::cerr << "btr-lcm-replay: replay reset (" << options_.reset << " message, utime " << msg.utime << ")\n";
    } catch (const std::exception &e) {
      std::cerr << "btr-lcm-replay: reset on " << options_.reset << " failed: " << e.what() << "\n";
    } catch (...) {
      std::cerr << "btr-lcm-replay: reset on " << options_.reset << " failed\n";
    }
  }

  // Called between messages: steps a held message once its period has
  // passed, and keeps the robot stopped while sensors are missing.
  void tick() {
    const double now = btr_lcm::monotonic_seconds();
    if (pending_ && limiter_.allows(now)) {
      const btr::sensors_t msg = std::move(*pending_);
      pending_.reset();
      answer(msg, now);
    }
    const btr_safety::Reason reason = monitor_.zero_reason(now);
    if ((reason == btr_safety::Reason::no_data || reason == btr_safety::Reason::stale) &&
        now - last_zero_ >= zero_period_) {
      if (pending_) {  // a held message from before the sensors went stale is not stepped
        pending_.reset();
        limiter_.clear();
      }
      send_command(btr_lcm::wall_utime(), note(btr_safety::describe(reason), reason != btr_safety::Reason::none), now);
    }
  }

  // On exit the robot is always left with a zero command.
  void send_stop() {
    try {
      send_command(btr_lcm::wall_utime(), true, btr_lcm::monotonic_seconds());
    } catch (...) {
      std::cerr << "btr-lcm-replay: could not send the final zero command\n";
    }
  }

  // What was dropped or held back, for the exit message.
  std::string counts() const {
    return std::to_string(dropped_) + " undecodable messages dropped, " + std::to_string(limiter_.held()) +
           " sensors messages held by --min-period (" + std::to_string(limiter_.dropped()) +
           " of them replaced by a later one), " + std::to_string(blind_.refused()) +
           " blind steps refused";
  }

  // How often tick() must run: for the zero commands, and for held messages.
  double tick_period() const {
    if (limiter_.min_period() == 0.0) return zero_period_;
    return std::min(zero_period_, std::max(limiter_.min_period() / 4.0, 0.002));
  }

 private:
  // Steps the replay with one decoded sensors message and answers it.
  void answer(const btr::sensors_t &msg, double now) {
    limiter_.stepped(now);
    bool report = true, blind_stop = false;
    if (monitor_.can_step(now)) {
      if (msg.values.size() == replay_.sensor_count() && !blind_.admit(msg.values)) {
        blind_stop = true;  // the replay keeps its state until a reading returns
      } else {
        try {
          monitor_.step_done(replay_.step(msg.values, command_));
        } catch (const std::exception &e) {  // btr::Error, or running out of memory
          monitor_.step_failed();
          report_error(e.what(), msg.utime);
          report = false;
        }
      }
    }  // else finished: the replay is no longer stepped, its final state is reported
    const btr_safety::Reason reason = monitor_.zero_reason(now);
    const bool zero = blind_stop ? note("all readings missing for more than " + std::to_string(blind_.limit()) +
                                            " steps (--max-blind-steps)", true)
                                 : note(btr_safety::describe(reason), reason != btr_safety::Reason::none);
    send_command(msg.utime, zero, now);
    if (report) send_status(msg.utime);
  }

  // A sensors message that cannot be decoded: dropped, logged (at most once a
  // second) and answered with a zero command, as a failed step.
  void drop(const std::string &why, std::int64_t utime, double now) {
    ++dropped_;
    monitor_.step_failed();
    std::uint64_t left_out = 0;
    if (drop_log_.due(now, left_out)) {
      std::cerr << "btr-lcm-replay: dropped a message on " << options_.sensors << ": " << why;
      if (left_out > 0) std::cerr << " (and " << left_out << " more since the last report)";
      std::cerr << "; sending a zero command\n";
    }
    send_command(utime, note(btr_safety::describe(btr_safety::Reason::error), true), now);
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
    monitor_.step_failed();
    send_stop();
  }

  // Logs changes of the zero-command reason; returns `zero`.
  bool note(const std::string &reason, bool zero) {
    const std::string text = zero ? reason : "";
    if (text != reason_) {
      std::cerr << "btr-lcm-replay: " << (zero ? reason + ": sending zero commands" : std::string("running"))
                << "\n";
      reason_ = text;
    }
    return zero;
  }

  void send_command(std::int64_t utime, bool zero, double now) {
    btr::command_t msg;
    msg.utime = utime;
    msg.count = static_cast<std::int32_t>(replay_.motor_count());
    if (!zero) {
      msg.values = command_;
    } else {
      msg.values.assign(replay_.motor_count(), 0.0);
      last_zero_ = now;
    }
    lcm_.publish(options_.command, &msg);
  }

  void send_status(std::int64_t utime) {
    btr::status_t msg;
    msg.utime = utime;
    msg.step = static_cast<std::int64_t>(replay_.step_count()) - 1;  // index of the last step
    msg.finished = replay_.finished();
    msg.end_probability = replay_.end_probability();
    try {
      msg.likely_demo = static_cast<std::int32_t>(replay_.most_likely_demo());
    } catch (const std::exception &e) {
      report_error(e.what(), utime);
      msg.likely_demo = -1;
    }
    lcm_.publish(options_.status, &msg);
  }

  // A misconfigured sensor driver fails every step: report each error once.
  void report_error(const std::string &what, std::int64_t utime) {
    if (what == last_error_) return;
    std::cerr << "btr-lcm-replay: step on " << options_.sensors << " message (utime " << utime
              << ") failed: " << what << "\n";
    last_error_ = what;
  }

  lcm::LCM &lcm_;
  const Options &options_;
  btr::Replay replay_;
  btr_safety::Monitor monitor_;
  btr_guards::StepLimiter limiter_;
  btr_guards::BlindSteps blind_;
  std::optional<btr::sensors_t> pending_;  // held by the step limiter
  std::vector<double> command_;
  double zero_period_;
  double last_zero_ = -1e300;
  std::string reason_;  // why the last command was zero, "" = the replay's command
  std::string last_error_;
  std::uint64_t dropped_ = 0;
  btr_guards::Throttle drop_log_{1.0}, rate_log_{5.0};
};

int run(const Options &options) {
  btr::Model model = [&] {
    try {
      return btr::Model::from_file(options.demos);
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
  ReplayNode node(lcm, model, options);
  lcm.subscribe(options.sensors, &ReplayNode::on_sensors, &node);
  lcm.subscribe(options.reset, &ReplayNode::on_reset, &node);
  btr_lcm::install_stop_handlers();
  std::cerr << "btr-lcm-replay: " << model.demo_count() << " demonstrations, " << model.sensor_count()
            << " sensors, " << model.motor_count() << " motors; listening on " << options.sensors
            << " (reset: " << options.reset << ")\n";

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
