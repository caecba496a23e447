// btr-lcm-replay - replays recorded demonstrations on a robot that speaks LCM.
//
// Every btr.sensors_t message is one replay step: the program answers it with
// a btr.command_t and a btr.status_t carrying the sensors message's utime.
// A zero command is sent instead of the replayed one when the sensors are
// stale, when the replay has finished (unless --keep-going), and when a library
// call fails; while no sensors arrive, zero commands are repeated at 10 Hz
// (or faster for short timeouts) with the current time as utime. A btr.reset_t
// message restarts the replay from its initial state, as for a new run.
#include <btr/btr.hpp>
#include <getopt.h>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "btr/command_t.hpp"
#include "btr/reset_t.hpp"
#include "btr/sensors_t.hpp"
#include "btr/status_t.hpp"
#include "btr_safety.hpp"
#include "cli.hpp"

namespace {

const char *const usage_text =
    "usage: btr-lcm-replay --demos PATH [--sensors CHANNEL] [--command CHANNEL]\n"
    "                      [--status CHANNEL] [--reset CHANNEL] [--timeout SECONDS] [--url URL]\n"
    "                      [--keep-going]\n"
    "\n"
    "  --demos PATH        demo-set JSON file (channels, parameters, demonstrations)\n"
    "  --sensors CHANNEL   btr.sensors_t input channel (default SENSORS)\n"
    "  --command CHANNEL   btr.command_t output channel (default COMMAND)\n"
    "  --status CHANNEL    btr.status_t output channel (default BTR_STATUS)\n"
    "  --reset CHANNEL     btr.reset_t input channel: restart the replay (default BTR_RESET)\n"
    "  --timeout SECONDS   sensors older than this are stale: zero command (default 0.5)\n"
    "  --url URL           LCM provider URL (default: LCM_DEFAULT_URL or liblcm's default)\n"
    "  --keep-going        keep sending the replayed command after the replay has finished\n";

struct Options {
  std::string demos;
  std::string sensors = "SENSORS";
  std::string command = "COMMAND";
  std::string status = "BTR_STATUS";
  std::string reset = "BTR_RESET";
  std::string url;
  double timeout = 0.5;
  bool keep_going = false;
};

Options parse_options(int argc, char **argv) {
  enum { demos = 1, sensors, command, status, reset, timeout, url, keep_going, help };
  const option long_options[] = {
      {"demos", required_argument, nullptr, demos},     {"sensors", required_argument, nullptr, sensors},
      {"command", required_argument, nullptr, command}, {"status", required_argument, nullptr, status},
      {"reset", required_argument, nullptr, reset},
      {"timeout", required_argument, nullptr, timeout}, {"url", required_argument, nullptr, url},
      {"keep-going", no_argument, nullptr, keep_going}, {"help", no_argument, nullptr, help},
      {nullptr, 0, nullptr, 0}};
  Options o;
  opterr = 0;
  int c;
  while ((c = getopt_long(argc, argv, ":", long_options, nullptr)) != -1) {
    switch (c) {
      case demos: o.demos = optarg; break;
      case sensors: o.sensors = btr_lcm::channel_name("sensors", optarg); break;
      case command: o.command = btr_lcm::channel_name("command", optarg); break;
      case status: o.status = btr_lcm::channel_name("status", optarg); break;
      case reset: o.reset = btr_lcm::channel_name("reset", optarg); break;
      case timeout: o.timeout = btr_lcm::positive_number("timeout", optarg); break;
      case url: o.url = optarg; break;
      case keep_going: o.keep_going = true; break;
      case help: std::cout << usage_text; std::exit(0);
      case ':': throw btr_lcm::UsageError(std::string(argv[optind - 1]) + " needs a value");
      default: throw btr_lcm::UsageError(std::string("unknown option ") + argv[optind - 1]);
    }
  }
  if (optind < argc) throw btr_lcm::UsageError(std::string("unexpected argument '") + argv[optind] + "'");
  if (o.demos.empty()) throw btr_lcm::UsageError("--demos PATH is required");
  const std::pair<const char *, const std::string *> channels[] = {
      {"--sensors", &o.sensors}, {"--command", &o.command}, {"--status", &o.status}, {"--reset", &o.reset}};
  for (std::size_t i = 0; i < 4; ++i)
    for (std::size_t j = i + 1; j < 4; ++j)
      if (*channels[i].second == *channels[j].second)
        throw btr_lcm::UsageError(std::string(channels[i].first) + " and " + channels[j].first + " are both " +
                                  *channels[i].second + "; each channel carries one message type");
  return o;
}

class ReplayNode {
 public:
  ReplayNode(lcm::LCM &lcm, const btr::Model &model, const Options &options)
      : lcm_(lcm),
        options_(options),
        replay_(model),
        monitor_(options.timeout, !options.keep_going, 1, btr_lcm::monotonic_seconds()),
        zero_period_(std::min(options.timeout / 4.0, 0.1)) {}

  void on_sensors(const lcm::ReceiveBuffer *, const std::string &, const btr::sensors_t *msg) {
    const double now = btr_lcm::monotonic_seconds();
    monitor_.sensors_received(now);
    // This runs inside liblcm's C code: nothing may throw out of it.
    bool report = true;
    if (monitor_.can_step(now)) {
      try {
        monitor_.step_done(replay_.step(msg->values, command_));
      } catch (const std::exception &e) {  // btr::Error, or running out of memory
        monitor_.step_failed();
        report_error(e.what(), msg->utime);
        report = false;
      }
    }  // else finished: the replay is no longer stepped, its final state is reported
    send_command(msg->utime, note(monitor_.zero_reason(now)), now);
    if (report) send_status(msg->utime);
  }

  // A new run: the replay starts again from its initial state and a finished
  // replay drives again. Stale-sensor rules are unchanged (they follow the
  // sensors, not the run).
  void on_reset(const lcm::ReceiveBuffer *, const std::string &, const btr::reset_t *msg) {
    try {  // inside liblcm's C code: nothing may throw out of it
      replay_.reset();
      monitor_.reset();
      last_error_.clear();
      std::cerr << "btr-lcm-replay: replay reset (" << options_.reset << " message, utime " << msg->utime
                << ")\n";
    } catch (const std::exception &e) {
      std::cerr << "btr-lcm-replay: reset on " << options_.reset << " failed: " << e.what() << "\n";
    }
  }

  // Called between messages: keeps the robot stopped while sensors are missing.
  void tick() {
    const double now = btr_lcm::monotonic_seconds();
    const btr_safety::Reason reason = monitor_.zero_reason(now);
    if ((reason == btr_safety::Reason::no_data || reason == btr_safety::Reason::stale) &&
        now - last_zero_ >= zero_period_) {
      send_command(btr_lcm::wall_utime(), note(reason), now);
    }
  }

  // On exit the robot is always left with a zero command.
  void send_stop() { send_command(btr_lcm::wall_utime(), true, btr_lcm::monotonic_seconds()); }

  double tick_period() const { return zero_period_; }

 private:
  // Logs changes of the zero-command reason; true when a zero command is due.
  bool note(btr_safety::Reason reason) {
    if (reason != reason_) {
      std::cerr << "btr-lcm-replay: " << btr_safety::describe(reason)
                << (reason == btr_safety::Reason::none ? "" : ": sending zero commands") << "\n";
      reason_ = reason;
    }
    return reason != btr_safety::Reason::none;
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
  std::vector<double> command_;
  double zero_period_;
  double last_zero_ = -1e300;
  btr_safety::Reason reason_ = btr_safety::Reason::none;
  std::string last_error_;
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
  while (!btr_lcm::stop_requested) {
    if (lcm.handleTimeout(wait_ms) < 0 && !btr_lcm::stop_requested) {
      std::cerr << "btr-lcm-replay: LCM receive failed\n";
      status = 1;
      break;
    }
    node.tick();
  }
  node.send_stop();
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
  }
}
