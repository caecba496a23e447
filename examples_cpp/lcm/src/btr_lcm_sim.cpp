// btr-lcm-sim - the simulated e-puck on LCM: runs `btr-sim robot ...` (the
// command after `--`) and puts its robot on channels.
//
//   SENSORS    btr.sensors_t  published: the 7 readings, one message per period,
//                             utime = the simulated time in microseconds
//   COMMAND    btr.command_t  published while recording (the scripted teleoperator's
//                             wheels, just before each reading); subscribed during
//                             replay (btr-lcm-replay's answer, matched by utime)
//   BTR_STATUS btr.status_t   subscribed during replay: `finished`
//   BTR_RESET  btr.reset_t    published before every trial
//
// While recording, every demonstration is logged by an lcm-logger of its own
// (--log-dir DIR: DIR/demo-001.lcmlog, ...), for `btr-lcm-record --log`.
// In lockstep the world waits for the answer to each reading (at most
// --timeout seconds, then the period is missed); in real time it runs at the
// period of the simulation on the wall clock and the command in force is the
// last one received. --stats FILE writes the measured rates and latencies
// (sensors published -> command received) as JSON.
//
// `btr-lcm-sim robot --sim BTR_SIM ...` is the simulated e-puck standing in
// for a robot, its drivers and its joystick, in real time, for a walkthrough:
// nothing moves until asked. `btr-lcm-sim drive` (a btr.sim_request_t on
// BTR_SIM_REQUEST) has the scripted teleoperator drive the next demonstration
// (the commands on COMMAND, the readings on SENSORS, for the user's
// lcm-logger); `btr-lcm-sim trial` runs the next replay, btr-lcm-replay
// driving. Each is answered by btr.sim_report_t messages on BTR_SIM_REPORT,
// the last one saying how it went.
#include <getopt.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "btr/command_t.hpp"
#include "btr/reset_t.hpp"
#include "btr/sensors_t.hpp"
#include "btr/sim_report_t.hpp"
#include "btr/sim_request_t.hpp"
#include "btr/status_t.hpp"
#include "cli.hpp"

namespace {

using json = nlohmann::json;

const char *const usage_text =
    "usage: btr-lcm-sim [--sensors CH] [--command CH] [--status CH] [--reset CH] [--log-dir DIR]\n"
    "                   [--timeout SECONDS] [--stats FILE] [--url URL] -- btr-sim robot ...\n"
    "\n"
    "  --sensors CHANNEL   btr.sensors_t channel of the readings (default SENSORS)\n"
    "  --command CHANNEL   btr.command_t channel: teleoperator out, replay in (default COMMAND)\n"
    "  --status CHANNEL    btr.status_t channel of the replay (default BTR_STATUS)\n"
    "  --reset CHANNEL     btr.reset_t channel, published before each trial (default BTR_RESET)\n"
    "  --log-dir DIR       recording: one lcm-logger log per demonstration in DIR\n"
    "  --timeout SECONDS   lockstep: wall time to wait for an answer (default 5)\n"
    "  --stats FILE        write the measured rates and latencies as JSON\n"
    "  --url URL           LCM provider URL (default: LCM_DEFAULT_URL or liblcm's default)\n"
    "\n"
    "       btr-lcm-sim robot --sim BTR_SIM [--task TASK] [--demos N] [--trials N] [--seed S]\n"
    "                   [--record-seed S] [--out DIR] [channel options, --url URL]\n"
    "       btr-lcm-sim drive|trial [--timeout SECONDS] [--url URL]\n"
    "\n"
    "  robot: the simulated e-puck standing in for a robot and its joystick, in real time;\n"
    "  nothing moves until asked (btr.sim_request_t on BTR_SIM_REQUEST, answered on BTR_SIM_REPORT):\n"
    "  drive: the scripted teleoperator drives the next of --demos demonstrations (default 4);\n"
    "  trial: the next of --trials replays (default 2), btr-lcm-replay driving; after the last,\n"
    "  the outcomes and the traces in --out (default ~/btr-sim/lcm-robot). Both wait for the\n"
    "  answer (at most --timeout seconds, default 120) and exit 1 when it is a failure.\n";

struct Options {
  std::string sensors = "SENSORS", command = "COMMAND", status = "BTR_STATUS", reset = "BTR_RESET";
  std::string log_dir, stats, url;
  double timeout = 5.0;
  std::vector<std::string> sim;
  bool stand_in = false;  // `robot`: records for the user's lcm-logger, needs no --log-dir
};

Options parse_options(int argc, char **argv) {
  enum { sensors = 1, command, status, reset, log_dir, timeout, stats, url, help };
  const option long_options[] = {{"sensors", required_argument, nullptr, sensors},
                                 {"command", required_argument, nullptr, command},
                                 {"status", required_argument, nullptr, status},
                                 {"reset", required_argument, nullptr, reset},
                                 {"log-dir", required_argument, nullptr, log_dir},
                                 {"timeout", required_argument, nullptr, timeout},
                                 {"stats", required_argument, nullptr, stats},
                                 {"url", required_argument, nullptr, url},
                                 {"help", no_argument, nullptr, help},
                                 {nullptr, 0, nullptr, 0}};
  Options o;
  opterr = 0;
  int c;
  while ((c = getopt_long(argc, argv, ":", long_options, nullptr)) != -1) {
    switch (c) {
      case sensors: o.sensors = btr_lcm::channel_name("sensors", optarg); break;
      case command: o.command = btr_lcm::channel_name("command", optarg); break;
      case status: o.status = btr_lcm::channel_name("status", optarg); break;
      case reset: o.reset = btr_lcm::channel_name("reset", optarg); break;
      case log_dir: o.log_dir = optarg; break;
      case timeout: o.timeout = btr_lcm::positive_number("timeout", optarg); break;
      case stats: o.stats = optarg; break;
      case url: o.url = optarg; break;
      case help: std::cout << usage_text; std::exit(0);
      case ':': throw btr_lcm::UsageError(std::string(argv[optind - 1]) + " needs a value");
      default: throw btr_lcm::UsageError(std::string("unknown option ") + argv[optind - 1]);
    }
  }
  // getopt_long stops at "--"; everything after it is the simulator's command line
  if (optind >= argc) throw btr_lcm::UsageError("the simulator's command line is missing (-- btr-sim robot ...)");
  if (std::string(argv[optind - 1]) != "--") {
    throw btr_lcm::UsageError(std::string("unexpected argument '") + argv[optind] + "' (put -- before the simulator)");
  }
  for (int i = optind; i < argc; ++i) o.sim.emplace_back(argv[i]);
  return o;
}

// The simulator as a child process, spoken to over two pipes.
class Simulator {
 public:
  explicit Simulator(const std::vector<std::string> &command) {
    int to_child[2], from_child[2];
    if (pipe(to_child) != 0 || pipe(from_child) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      dup2(to_child[0], 0);
      dup2(from_child[1], 1);
      close(to_child[1]);
      close(from_child[0]);
      std::vector<char *> args;
      for (const auto &a : command) args.push_back(const_cast<char *>(a.c_str()));
      args.push_back(nullptr);
      execvp(args[0], args.data());
      std::perror(args[0]);
      _exit(127);
    }
    close(to_child[0]);
    close(from_child[1]);
    in_ = fdopen(from_child[0], "r");
    out_ = fdopen(to_child[1], "w");
  }

  // The next event, or nothing when the simulator closed its output.
  std::optional<json> next() {
    std::string line;
    int ch;
    while ((ch = std::fgetc(in_)) != EOF && ch != '\n') line.push_back(static_cast<char>(ch));
    if (line.empty() && ch == EOF) return std::nullopt;
    return json::parse(line);
  }

  void answer(const json &a) {
    const std::string text = a.dump() + "\n";
    std::fputs(text.c_str(), out_);
    std::fflush(out_);
  }

  int wait() {
    std::fclose(out_);
    std::fclose(in_);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

  // Ends a session that is not finished.
  void kill_and_wait() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    wait();
  }

  Simulator(const Simulator &) = delete;
  Simulator &operator=(const Simulator &) = delete;

 private:
  pid_t pid_ = -1;
  FILE *in_ = nullptr;
  FILE *out_ = nullptr;
};

json percentiles(std::vector<double> v) {
  if (v.empty()) return nullptr;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(std::lround(p * (v.size() - 1))))]; };
  double sum = 0;
  for (double x : v) sum += x;
  return {{"n", v.size()}, {"min", v.front()}, {"p50", q(0.5)}, {"p90", q(0.9)}, {"p99", q(0.99)},
          {"max", v.back()}, {"mean", sum / static_cast<double>(v.size())}};
}

class Bridge {
 public:
  Bridge(lcm::LCM &lcm, const Options &o) : lcm_(lcm), o_(o) {
    lcm_.subscribe(o.command, &Bridge::on_command, this);
    lcm_.subscribe(o.status, &Bridge::on_status, this);
  }

  json handle(const json &e) {
    const std::string kind = e.at("event");
    if (kind == "hello") {
      lockstep_ = e.at("clock") == "lockstep";
      period_ = e.at("period");
      phase_ = e.at("phase");
      if (phase_ == "record" && o_.log_dir.empty() && !o_.stand_in) {
        throw std::runtime_error("recording needs --log-dir");
      }
      tick_ = btr_lcm::monotonic_seconds();
      return {{"ok", true}};
    }
    if (kind == "demo_start") {
      char name[64];
      std::snprintf(name, sizeof name, "/demo-%03d.lcmlog", e.at("demo").get<int>() + 1);
      if (!o_.log_dir.empty()) start_logger(o_.log_dir + name);
      tick_ = btr_lcm::monotonic_seconds();
      return {{"ok", true}};
    }
    if (kind == "sample") {
      btr::command_t teleop;
      teleop.utime = utime(e);
      teleop.values = e.at("teleop").get<std::vector<double>>();
      teleop.count = static_cast<std::int32_t>(teleop.values.size());
      publish(o_.command, teleop);
      logged_ += event_bytes(o_.command, teleop.getEncodedSize());
      publish_sensors(e);
      if (lockstep_) {
        wait_for_logger(false);
      } else {
        next_tick();
      }
      return {{"ok", true}};
    }
    if (kind == "demo_end") {
      stop_logger();
      return {{"ok", true}};
    }
    if (kind == "trial_start") {
      btr::reset_t reset;
      reset.utime = btr_lcm::wall_utime();
      lcm_.publish(o_.reset, &reset);
      commands_.clear();
      finished_.clear();
      seen_ = 0;
      tick_ = btr_lcm::monotonic_seconds();
      return {{"ok", true}};
    }
    if (kind == "sensors") return reading(e);
    if (kind == "trial_end" || kind == "end") return {{"ok", true}};
    throw std::runtime_error("unknown event '" + kind + "'");
  }

  void write_stats() const {
    if (o_.stats.empty()) return;
    std::vector<double> gaps;
    for (std::size_t i = 1; i < sent_.size(); ++i) gaps.push_back(sent_[i] - sent_[i - 1]);
    json rate = nullptr;
    if (sent_.size() > 1 && sent_.back() > sent_.front()) {
      rate = static_cast<double>(sent_.size() - 1) / (sent_.back() - sent_.front());
    }
    const json stats = {{"middleware", "lcm"},
                        {"phase", phase_},
                        {"clock", lockstep_ ? "lockstep" : "realtime"},
                        {"sensor_messages", sent_.size()},
                        {"sensor_rate_hz", rate},
                        {"sensor_period_s", percentiles(gaps)},
                        {"latency_s", percentiles(latencies_)},
                        {"unanswered_in_period", late_}};
    std::ofstream(o_.stats) << stats.dump() << "\n";
  }

  ~Bridge() { stop_logger(); }

 private:
  static std::int64_t utime(const json &e) { return std::llround(e.at("time").get<double>() * 1e6); }

  void publish_sensors(const json &e) {
    btr::sensors_t msg;
    msg.utime = utime(e);
    msg.values = e.at("sensors").get<std::vector<double>>();
    msg.count = static_cast<std::int32_t>(msg.values.size());
    last_utime_ = msg.utime;
    sent_.push_back(btr_lcm::monotonic_seconds());
    sent_at_[msg.utime] = sent_.back();
    publish(o_.sensors, msg);
    if (logger_ > 0) logged_ += event_bytes(o_.sensors, msg.getEncodedSize());
  }

  // Size of one event in an LCM log: sync word, event number, timestamp,
  // channel and data lengths, then the channel name and the message.
  static off_t event_bytes(const std::string &channel, int encoded) {
    return 4 + 8 + 8 + 4 + 4 + static_cast<off_t>(channel.size()) + encoded;
  }

  // Recording: waits until the logger has written what was sent, so that
  // nothing piles up in its socket buffer while it is starved of CPU (and is
  // lost when the buffer is full). `logged_` counts the bytes of the
  // demonstration's events. lcm-logger flushes on an event that comes more
  // than 1 ms after its last flush: while its file stops growing, a probe on a
  // channel of its own (at most one per 20 ms) makes it flush. Probes only add
  // to the file; with `exact` (at the end of a demonstration) the file's
  // probes are counted out, so that a lost message shows.
  void wait_for_logger(bool exact) {
    const double end = btr_lcm::monotonic_seconds() + std::max(o_.timeout, 30.0);
    btr::reset_t probe;
    probe.utime = 0;
    const off_t probe_bytes = event_bytes(probe_channel_, probe.getEncodedSize());
    off_t last_size = -1;
    double last_growth = btr_lcm::monotonic_seconds(), last_probe = -1e300;
    struct stat info {};
    while (true) {
      const off_t size = stat(log_path_.c_str(), &info) == 0 ? info.st_size : 0;
      const double now = btr_lcm::monotonic_seconds();
      if (size >= logged_ + probe_bytes) {  // at least the probe that showed the logger ready
        if (!exact) return;
        std::ifstream in(log_path_, std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        off_t probes = 0;
        for (std::size_t at = bytes.find(probe_channel_); at != std::string::npos;
             at = bytes.find(probe_channel_, at + 1)) {
          ++probes;
        }
        const off_t demo = static_cast<off_t>(bytes.size()) - probes * probe_bytes;
        if (demo == logged_) return;
        if (demo > logged_) {
          throw std::runtime_error(log_path_ + " holds " + std::to_string(demo) + " bytes of messages, " +
                                   std::to_string(logged_) + " were sent: something else is on this LCM network");
        }
      }
      if (size != last_size) {
        last_size = size;
        last_growth = now;
      }
      if (now > end) {
        throw std::runtime_error("lcm-logger wrote " + std::to_string(size) + " bytes to " + log_path_ +
                                 ", short of the " + std::to_string(logged_) + " bytes sent: messages were lost");
      }
      if (now - last_growth > 0.003 && now - last_probe > 0.02) {
        publish(probe_channel_, probe);
        last_probe = now;
      }
      usleep(500);
    }
  }

  // Publishes, retrying a send the kernel refused for lack of buffers.
  template <class Message>
  void publish(const std::string &channel, const Message &msg) {
    for (int attempt = 0; lcm_.publish(channel, &msg) != 0; ++attempt) {
      if (attempt == 100) throw std::runtime_error("cannot publish on " + channel);
      usleep(1000);
    }
  }

  json reading(const json &e) {
    publish_sensors(e);
    const std::int64_t t = last_utime_;
    if (lockstep_) {
      if (!wait_until([&] { return commands_.count(t) > 0; }, o_.timeout)) {
        return {{"command", nullptr}, {"finished", false}};
      }
      // the status follows the command on the same socket (none after a failed step)
      wait_until([&] { return finished_.count(t) > 0; }, 0.2);
      const bool finished = finished_.count(t) > 0 && finished_[t];
      return {{"command", commands_[t]}, {"finished", finished}};
    }
    next_tick();
    if (commands_.count(t) == 0) ++late_;
    json command = nullptr;
    if (latest_seq_ > seen_) command = latest_;
    seen_ = latest_seq_;
    return {{"command", command}, {"finished", latest_finished_}};
  }

  void on_command(const lcm::ReceiveBuffer *, const std::string &, const btr::command_t *msg) {
    if (phase_ != "replay") return;  // our own teleoperator's commands
    const auto sent = sent_at_.find(msg->utime);
    if (sent == sent_at_.end()) return;  // not an answer to a reading (zero commands while idle)
    if (commands_.count(msg->utime) == 0) latencies_.push_back(btr_lcm::monotonic_seconds() - sent->second);
    commands_[msg->utime] = msg->values;
    latest_ = msg->values;
    ++latest_seq_;
  }

  void on_status(const lcm::ReceiveBuffer *, const std::string &, const btr::status_t *msg) {
    finished_[msg->utime] = msg->finished;
    if (sent_at_.count(msg->utime)) latest_finished_ = msg->finished;
  }

  template <class Done>
  bool wait_until(Done done, double seconds) {
    const double end = btr_lcm::monotonic_seconds() + seconds;
    while (!done()) {
      const double left = end - btr_lcm::monotonic_seconds();
      if (left <= 0 || btr_lcm::stop_requested) return false;
      if (lcm_.handleTimeout(std::max(1, static_cast<int>(std::min(left, 0.05) * 1000))) < 0) {
        throw std::runtime_error("LCM receive failed");
      }
    }
    return true;
  }

  // Real time: handle messages until the end of the current period (absolute schedule).
  void next_tick() {
    tick_ += period_;
    wait_until([] { return false; }, tick_ - btr_lcm::monotonic_seconds());
    if (btr_lcm::monotonic_seconds() - tick_ > period_) tick_ = btr_lcm::monotonic_seconds();
  }

  // One lcm-logger per demonstration, flushing every millisecond; it is ready once a
  // probe message (on a channel of its own) is in its file.
  void start_logger(const std::string &path) {
    logger_ = fork();
    if (logger_ < 0) throw std::runtime_error("fork failed");
    if (logger_ == 0) {
      std::vector<std::string> args = {"lcm-logger", "--quiet", "--force", "--flush-interval=1", path};
      if (!o_.url.empty()) args.insert(args.begin() + 1, "--lcm-url=" + o_.url);
      std::vector<char *> argv;
      for (auto &a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execvp("lcm-logger", argv.data());
      std::perror("lcm-logger");
      _exit(127);
    }
    log_path_ = path;
    btr::reset_t probe;
    probe.utime = 0;
    logged_ = 0;
    const double end = btr_lcm::monotonic_seconds() + 10.0;
    struct stat info {};
    while (stat(path.c_str(), &info) != 0 || info.st_size == 0) {
      if (btr_lcm::monotonic_seconds() > end) throw std::runtime_error("lcm-logger did not start logging " + path);
      publish(probe_channel_, probe);
      usleep(5000);
    }
  }

  // Stops the logger once it has written everything sent.
  void stop_logger() {
    if (logger_ <= 0) return;
    try {
      wait_for_logger(true);
    } catch (const std::exception &e) {
      std::cerr << "btr-lcm-sim: " << e.what() << "\n";
    }
    kill(logger_, SIGINT);
    int status = 0;
    waitpid(logger_, &status, 0);
    logger_ = -1;
  }

  lcm::LCM &lcm_;
  const Options &o_;
  bool lockstep_ = true;
  double period_ = 0.1, tick_ = 0.0;
  std::string phase_;
  std::int64_t last_utime_ = 0;
  std::vector<double> sent_;
  std::map<std::int64_t, double> sent_at_;
  std::map<std::int64_t, std::vector<double>> commands_;
  std::map<std::int64_t, bool> finished_;
  std::vector<double> latest_;
  bool latest_finished_ = false;
  std::uint64_t latest_seq_ = 0, seen_ = 0;
  std::vector<double> latencies_;
  std::size_t late_ = 0;
  pid_t logger_ = -1;
  std::string log_path_;
  off_t logged_ = 0;  // bytes the log file holds once the logger has written all we sent
  const std::string probe_channel_ = "BTR_SIM_LOGGER_PROBE";
};


// ---- the stand-in for a robot (`btr-lcm-sim robot`) --------------------------

struct RobotOptions {
  Options bridge;
  std::string sim, task = "go-to-room", out, request = "BTR_SIM_REQUEST", report = "BTR_SIM_REPORT";
  std::uint64_t demos = 4, trials = 2, seed = 2, record_seed = 1;
};

// What each task's full training set reaches in `btr-sim eval` (sim/RESULTS.md), beside
// a result of fewer demonstrations, which does worse.
std::string in_context(const std::string &task, std::uint64_t demos) {
  struct Full {
    const char *task;
    std::uint64_t demos, trials;
    const char *success;
  };
  static const Full full[] = {{"look", 10, 500, "87.6"},
                              {"dead-end", 140, 500, "98.2"},
                              {"go-to-room", 120, 400, "83.75"},
                              {"complex", 120, 240, "42.5"}};
  for (const Full &f : full) {
    if (task != f.task) continue;
    if (demos >= f.demos) {
      return std::string(" (the full training set: ") + f.success + " % success over " +
             std::to_string(f.trials) + " trials in sim/RESULTS.md)";
    }
    return " (" + std::to_string(demos) + " of the task's " + std::to_string(f.demos) +
           " training demonstrations, so expect fewer successes; the full set reaches " + f.success +
           " % over " + std::to_string(f.trials) + " trials, sim/RESULTS.md)";
  }
  return "";
}

std::string ending(const std::string &outcome) {
  static const std::map<std::string, std::string> endings = {
      {"success", "success: the task achieved without touching a wall"},
      {"collision", "collision: the robot touched a wall"},
      {"wrong_room", "wrong room: it ended in the room of the other colour"},
      {"not_in_front", "not in front: it turned outside the zone in front of the poster"},
      {"not_looking", "not looking: in front of the poster, the camera off it"},
      {"stopped", "stopped: it ended short of the target"}};
  const auto it = endings.find(outcome);
  return it == endings.end() ? outcome : it->second;
}

// One `btr-sim robot record|replay` session, read one event at a time: the
// simulator waits for the answer to each event, so an event held unanswered
// between two requests pauses the world.
class Session {
 public:
  explicit Session(const std::vector<std::string> &command) : sim_(command) {}

  json next() {
    std::optional<json> e = sim_.next();
    if (!e) throw std::runtime_error("the simulator ended without finishing its session");
    return *e;
  }
  void answer(const json &a) { sim_.answer(a); }
  // Answers the event that ended the previous request: the world goes on.
  void release() {
    if (held_) answer({{"ok", true}});
    held_ = false;
  }
  void hold() { held_ = true; }
  // Answers the session's `end` and checks the simulator's exit status.
  void finish() {
    answer({{"ok", true}});
    const json end = next();
    answer({{"ok", true}});
    const int status = sim_.wait();
    if (end.at("event") != "end" || status != 0) {
      throw std::runtime_error("the simulator did not end its session cleanly (exit status " +
                               std::to_string(status) + ")");
    }
  }
  void close() { sim_.kill_and_wait(); }

 private:
  Simulator sim_;
  bool held_ = false;
};

class StandIn {
 public:
  StandIn(lcm::LCM &lcm, const RobotOptions &o) : lcm_(lcm), o_(o), bridge_(lcm, o.bridge) {
    summary_ = o.out + "/summary.json";
    traces_ = o.out + "/traces-" + o.task + ".png";
    lcm_.subscribe(o.request, &StandIn::on_request, this);
  }

  ~StandIn() {
    for (auto *s : {&recording_, &replaying_}) {
      if (*s) (*s)->close();
    }
  }

  void run() {
    std::cerr << "btr-lcm-sim: the simulated e-puck (" << o_.task << ") is ready: " << o_.demos
              << " demonstrations to drive (btr-lcm-sim drive), then " << o_.trials
              << " trials (btr-lcm-sim trial); it writes to " << o_.out << std::endl;
    while (!btr_lcm::stop_requested) {
      if (lcm_.handleTimeout(100) < 0 && !btr_lcm::stop_requested) throw std::runtime_error("LCM receive failed");
      if (!pending_) continue;
      const std::int64_t id = *pending_;
      const std::string what = pending_what_;
      busy_ = id;
      report(id, false, true, what == "drive" ? "driving the next demonstration" : "running the next trial");
      bool ok = true;
      std::string text;
      try {
        text = what == "drive" ? drive() : trial();
      } catch (const std::exception &e) {
        ok = false;
        text = e.what();
      }
      std::cerr << "btr-lcm-sim: " << text << std::endl;
      report(id, true, ok, text);
      last_ = {id, ok, text};
      pending_.reset();
      busy_ = 0;
    }
  }

 private:
  void report(std::int64_t id, bool done, bool ok, const std::string &text) {
    btr::sim_report_t r;
    r.request = id;
    r.done = done;
    r.ok = ok;
    r.text = text;
    lcm_.publish(o_.report, &r);
  }

  // Called from every LCM wait, the sessions' included: a request repeated by
  // its sender is answered again, a new one while busy is refused.
  void on_request(const lcm::ReceiveBuffer *, const std::string &, const btr::sim_request_t *msg) {
    const std::int64_t id = msg->utime;
    if (id == busy_ || (pending_ && *pending_ == id)) return report(id, false, true, "under way");
    if (id == last_.id) return report(id, true, last_.ok, last_.text);
    if (msg->what != "drive" && msg->what != "trial") {
      return report(id, true, false, "unknown request '" + msg->what + "' (drive or trial)");
    }
    if (busy_ != 0 || pending_) return report(id, true, false, "busy with the previous request");
    pending_ = id;
    pending_what_ = msg->what;
  }

  std::string drive() {
    if (replaying_ || tried_ > 0) {
      throw std::runtime_error("the trials have begun: restart btr-lcm-sim robot to drive demonstrations again");
    }
    if (driven_ == o_.demos) {
      throw std::runtime_error("all " + std::to_string(o_.demos) + " demonstrations are driven (--demos " +
                               std::to_string(o_.demos) + "); replay them, or restart btr-lcm-sim robot with more");
    }
    const bool fresh = !recording_;
    if (fresh) recording_ = std::make_unique<Session>(command("record", o_.demos));
    Session &s = *recording_;
    try {
      if (fresh) s.answer(bridge_.handle(s.next()));  // hello
      s.release();
      const json start = s.next();
      if (start.at("event") != "demo_start") throw std::runtime_error("the simulator sent no demonstration");
      s.answer(bridge_.handle(start));
      const double began = btr_lcm::monotonic_seconds();
      json e;
      while ((e = s.next()).at("event") != "demo_end") s.answer(bridge_.handle(e));
      ++driven_;
      char line[256];
      std::snprintf(line, sizeof line, "demonstration %llu of %llu driven (%s): %d periods, %.1f s",
                    static_cast<unsigned long long>(driven_), static_cast<unsigned long long>(o_.demos),
                    start.at("label").get<std::string>().c_str(), e.at("samples").get<int>(),
                    btr_lcm::monotonic_seconds() - began);
      std::string text = line;
      if (driven_ < o_.demos) {
        s.hold();
        return text + "; stop lcm-logger now (Ctrl-C)";
      }
      s.finish();
      recording_.reset();
      return text + "; that was the last one: stop lcm-logger (Ctrl-C), convert the logs, then replay";
    } catch (const std::exception &error) {
      recording_->close();
      recording_.reset();
      driven_ = 0;
      throw std::runtime_error(std::string(error.what()) + "; the next drive starts again from the first demonstration");
    }
  }

  std::string trial() {
    if (recording_) {  // demonstrations left undriven: the replay uses those driven
      recording_->close();
      recording_.reset();
    }
    if (tried_ == o_.trials) {
      throw std::runtime_error("all " + std::to_string(o_.trials) + " trials are run (--trials " +
                               std::to_string(o_.trials) + "); the outcomes are in " + summary_);
    }
    const bool fresh = !replaying_;
    if (fresh) replaying_ = std::make_unique<Session>(replay_command());
    Session &s = *replaying_;
    try {
      if (fresh) {
        const json hello = s.next();
        period_ = hello.at("period");
        s.answer(bridge_.handle(hello));
      }
      s.release();
      const json start = s.next();
      if (start.at("event") != "trial_start") throw std::runtime_error("the simulator sent no trial");
      s.answer(bridge_.handle(start));  // resets btr-lcm-replay
      json e;
      while ((e = s.next()).at("event") != "trial_end") s.answer(bridge_.handle(e));
      ++tried_;
      const int steps = e.at("steps");
      char line[512];
      std::snprintf(line, sizeof line, "trial %llu of %llu (%s): %s, after %.1f s (%s)",
                    static_cast<unsigned long long>(tried_), static_cast<unsigned long long>(o_.trials),
                    start.at("label").get<std::string>().c_str(), ending(e.at("outcome")).c_str(), steps * period_,
                    e.at("finished").get<bool>() ? "the replay reported finished" : "the time limit");
      std::string text = line;
      if (e.at("missed").get<int>() == steps) {
        text += "; no command came on " + o_.bridge.command + " during the trial: is btr-lcm-replay running?";
      }
      if (tried_ < o_.trials) {
        s.hold();
        return text;
      }
      s.finish();
      replaying_.reset();
      return text + "\n" + outcomes();
    } catch (const std::exception &error) {
      replaying_->close();
      replaying_.reset();
      tried_ = 0;
      throw std::runtime_error(std::string(error.what()) + "; the next trial starts again from the first trial");
    }
  }

  std::vector<std::string> command(const std::string &phase, std::uint64_t demos) const {
    return {o_.sim, "robot", phase, "--task", o_.task, "--record-seed", std::to_string(o_.record_seed),
            "--demos", std::to_string(demos), "--clock", "realtime"};
  }

  // The demonstrations driven so far (the first of those chosen for --demos are those
  // chosen for fewer), or all --demos when this robot drove none: they give the trials'
  // time limit.
  std::vector<std::string> replay_command() const {
    std::vector<std::string> c = command("replay", driven_ > 0 ? driven_ : o_.demos);
    for (const std::string &a : {std::string("--trials"), std::to_string(o_.trials), std::string("--seed"),
                                 std::to_string(o_.seed), std::string("-o"), summary_, std::string("--traces"),
                                 traces_}) {
      c.push_back(a);
    }
    return c;
  }

  std::string outcomes() const {
    std::ifstream in(summary_);
    const json summary = json::parse(in);
    std::string counts;
    for (const auto &[outcome, n] : summary.at("counts").items()) {
      if (n.get<int>() == 0) continue;
      counts += (counts.empty() ? "" : ", ") + outcome + " " + std::to_string(n.get<int>());
    }
    std::string text = std::to_string(summary.at("trials").get<int>()) + " trials with " +
                       std::to_string(summary.at("demos").get<int>()) + " demonstrations: " + counts;
    text += in_context(o_.task, summary.at("demos").get<std::uint64_t>());
    return text + "; traces: " + traces_;
  }

  struct Last {
    std::int64_t id = 0;
    bool ok = false;
    std::string text;
  };

  lcm::LCM &lcm_;
  const RobotOptions &o_;
  Bridge bridge_;
  std::string summary_, traces_;
  std::unique_ptr<Session> recording_, replaying_;
  std::uint64_t driven_ = 0, tried_ = 0;
  double period_ = 0.1;
  std::optional<std::int64_t> pending_;
  std::string pending_what_;
  std::int64_t busy_ = 0;
  Last last_;
};

RobotOptions parse_robot_options(int argc, char **argv) {
  RobotOptions o;
  o.bridge.stand_in = true;
  const char *home = std::getenv("HOME");
  o.out = std::string(home ? home : ".") + "/btr-sim/lcm-robot";
  btr_lcm::parse_command_line(
      argc, argv,
      {{"sim", true}, {"task", true}, {"demos", true}, {"trials", true}, {"seed", true}, {"record-seed", true},
       {"out", true}, {"sensors", true}, {"command", true}, {"status", true}, {"reset", true}, {"request", true},
       {"report", true}, {"url", true}, {"help", false}},
      [&](const std::string &name, const char *value) {
        if (name == "help") {
          std::cout << usage_text;
          std::exit(0);
        }
        if (name == "sim") o.sim = value;
        else if (name == "task") o.task = value;
        else if (name == "demos") o.demos = btr_lcm::count_number("demos", value);
        else if (name == "trials") o.trials = btr_lcm::count_number("trials", value);
        else if (name == "seed") o.seed = btr_lcm::count_number("seed", value);
        else if (name == "record-seed") o.record_seed = btr_lcm::count_number("record-seed", value);
        else if (name == "out") o.out = value;
        else if (name == "sensors") o.bridge.sensors = btr_lcm::channel_name("sensors", value);
        else if (name == "command") o.bridge.command = btr_lcm::channel_name("command", value);
        else if (name == "status") o.bridge.status = btr_lcm::channel_name("status", value);
        else if (name == "reset") o.bridge.reset = btr_lcm::channel_name("reset", value);
        else if (name == "request") o.request = btr_lcm::channel_name("request", value);
        else if (name == "report") o.report = btr_lcm::channel_name("report", value);
        else if (name == "url") o.bridge.url = value;
      });
  if (o.sim.empty()) throw btr_lcm::UsageError("robot needs --sim, the btr-sim executable");
  if (o.demos == 0 || o.trials == 0) throw btr_lcm::UsageError("--demos and --trials must be at least 1");
  const std::vector<std::string> channels = {o.bridge.sensors, o.bridge.command, o.bridge.status,
                                             o.bridge.reset,   o.request,        o.report};
  for (std::size_t i = 0; i < channels.size(); ++i) {
    for (std::size_t j = i + 1; j < channels.size(); ++j) {
      if (channels[i] == channels[j]) throw btr_lcm::UsageError("two options name the channel " + channels[i]);
    }
  }
  return o;
}

int run_robot(const RobotOptions &o) {
  if (access(o.sim.c_str(), X_OK) != 0) {
    throw std::runtime_error("--sim " + o.sim + ": no such executable (cargo build --release -p btr-sim)");
  }
  std::filesystem::create_directories(o.out);
  lcm::LCM lcm(o.bridge.url);
  if (!lcm.good()) throw std::runtime_error("cannot open LCM; is there a multicast route (224.0.0.0/4)?");
  btr_lcm::install_stop_handlers();
  signal(SIGPIPE, SIG_IGN);  // a simulator that died is reported by its pipe's read, not a signal
  StandIn robot(lcm, o);
  robot.run();
  return 0;
}

// `btr-lcm-sim drive|trial`: sends the request until the robot takes it, then
// waits for its outcome.
int run_request(const std::string &what, int argc, char **argv) {
  std::string request = "BTR_SIM_REQUEST", report = "BTR_SIM_REPORT", url;
  double timeout = 120.0;
  btr_lcm::parse_command_line(argc, argv,
                              {{"timeout", true}, {"request", true}, {"report", true}, {"url", true}, {"help", false}},
                              [&](const std::string &name, const char *value) {
                                if (name == "help") {
                                  std::cout << usage_text;
                                  std::exit(0);
                                }
                                if (name == "timeout") timeout = btr_lcm::positive_number("timeout", value);
                                else if (name == "request") request = btr_lcm::channel_name("request", value);
                                else if (name == "report") report = btr_lcm::channel_name("report", value);
                                else if (name == "url") url = value;
                              });
  lcm::LCM lcm(url);
  if (!lcm.good()) throw std::runtime_error("cannot open LCM; is there a multicast route (224.0.0.0/4)?");
  btr_lcm::install_stop_handlers();
  btr::sim_request_t msg;
  msg.utime = btr_lcm::wall_utime();
  msg.what = what;
  std::optional<btr::sim_report_t> taken, done;
  struct Handler {
    std::int64_t id;
    std::optional<btr::sim_report_t> *taken, *done;
    void on(const lcm::ReceiveBuffer *, const std::string &, const btr::sim_report_t *r) {
      if (r->request != id) return;
      (r->done ? *done : *taken) = *r;
    }
  } handler{msg.utime, &taken, &done};
  lcm.subscribe(report, &Handler::on, &handler);
  const double start = btr_lcm::monotonic_seconds();
  double sent = -1e300;
  while (!done && !btr_lcm::stop_requested) {
    const double now = btr_lcm::monotonic_seconds();
    if (!taken && now - start > 5.0) {
      std::cerr << "btr-lcm-sim " << what << ": no simulated robot answered on " << report
                << " within 5 s (is btr-lcm-sim robot running, with the same LCM_DEFAULT_URL and a multicast "
                   "route?)\n";
      return 1;
    }
    if (now - start > timeout) {
      std::cerr << "btr-lcm-sim " << what << ": no outcome within " << timeout << " s\n";
      return 1;
    }
    if (!taken && now - sent > 0.5) {  // UDP: repeated until taken (the robot knows the repeats)
      lcm.publish(request, &msg);
      sent = now;
    }
    if (lcm.handleTimeout(50) < 0 && !btr_lcm::stop_requested) throw std::runtime_error("LCM receive failed");
  }
  if (!done) return 130;
  (done->ok ? std::cout : std::cerr) << done->text << "\n";
  return done->ok ? 0 : 1;
}

int run(const Options &o) {
  lcm::LCM lcm(o.url);
  if (!lcm.good()) throw std::runtime_error("cannot open LCM; is there a multicast route (224.0.0.0/4)?");
  btr_lcm::install_stop_handlers();
  Simulator sim(o.sim);
  Bridge bridge(lcm, o);
  while (!btr_lcm::stop_requested) {
    const std::optional<json> event = sim.next();
    if (!event) break;
    json answer;
    try {
      answer = bridge.handle(*event);
    } catch (const std::exception &e) {  // reported to the simulator, which ends the session
      answer = {{"error", e.what()}};
    }
    sim.answer(answer);
  }
  const int status = sim.wait();
  bridge.write_stats();
  return status;
}

}  // namespace

int main(int argc, char **argv) {
  try {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "robot") return run_robot(parse_robot_options(argc - 1, argv + 1));
    if (mode == "drive" || mode == "trial") return run_request(mode, argc - 1, argv + 1);
    return run(parse_options(argc, argv));
  } catch (const btr_lcm::UsageError &e) {
    std::cerr << "btr-lcm-sim: " << e.what() << "\n\n" << usage_text;
    return 2;
  } catch (const std::exception &e) {
    std::cerr << "btr-lcm-sim: " << e.what() << "\n";
    return 1;
  }
}
