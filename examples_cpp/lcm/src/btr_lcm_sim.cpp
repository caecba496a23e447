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
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "btr/command_t.hpp"
#include "btr/reset_t.hpp"
#include "btr/sensors_t.hpp"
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
    "  --url URL           LCM provider URL (default: LCM_DEFAULT_URL or liblcm's default)\n";

struct Options {
  std::string sensors = "SENSORS", command = "COMMAND", status = "BTR_STATUS", reset = "BTR_RESET";
  std::string log_dir, stats, url;
  double timeout = 5.0;
  std::vector<std::string> sim;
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
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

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
      if (phase_ == "record" && o_.log_dir.empty()) throw std::runtime_error("recording needs --log-dir");
      tick_ = btr_lcm::monotonic_seconds();
      return {{"ok", true}};
    }
    if (kind == "demo_start") {
      char name[64];
      std::snprintf(name, sizeof name, "/demo-%03d.lcmlog", e.at("demo").get<int>() + 1);
      start_logger(o_.log_dir + name);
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
    return run(parse_options(argc, argv));
  } catch (const btr_lcm::UsageError &e) {
    std::cerr << "btr-lcm-sim: " << e.what() << "\n\n" << usage_text;
    return 2;
  } catch (const std::exception &e) {
    std::cerr << "btr-lcm-sim: " << e.what() << "\n";
    return 1;
  }
}
