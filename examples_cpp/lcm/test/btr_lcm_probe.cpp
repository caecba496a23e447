// btr-lcm-probe - test driver for the btr LCM programs (scripts/test-lcm.sh).
//
// It plays the robot's side over real LCM, using golden case files
// (SPEC §9, §12) for demonstrations, observations and expected results:
//
//   golden CASE [--keep-going]      feed the observations to a running
//                                   btr-lcm-replay one at a time; check every
//                                   command and status against `expected`
//   stale CASE --timeout S          stream a few observations, stop, and time
//                                   the zero command
//   reset CASE                      play CASE through (the replay finishes),
//                                   send btr.reset_t, then play it again: the
//                                   second run must match `expected` from step 0
//   error CASE                      an infinite reading and a wrong-sized
//                                   sensors message each get a zero command,
//                                   and the replay then carries on unchanged
//   teleop CASE --demo I [--rate HZ]  publish demonstration I as teleop
//                                   traffic: command_t then sensors_t per sample
//   same-demo CASE --demo I CSV [--subset]  the CSV holds exactly demonstration
//                                   I's samples (--subset: each row is one of them)
//   demo-set CASE OUT.json CSV...   write a demo set with CASE's channels and
//                                   parameters listing the CSV files
//   forged CASE                     forged and damaged sensors and reset messages
//                                   (counts of -1, INT32_MIN, 2^31-1, too many
//                                   values, short, long, foreign fingerprint, empty)
//                                   each get a zero command and no status; the
//                                   replay then answers the next valid message
//                                   as step 1
//   forged-record CASE --demo I     teleop traffic of demonstration I with forged
//                                   messages between the samples (for btr-lcm-record)
//   flood CASE --min-period S       sensors messages at ~1 kHz: at most one step
//                                   per S seconds, the latest message is answered
//   blind CASE --max-blind-steps N  all-missing observations: N steps, then zero
//                                   commands without stepping until a reading
//   blind-mix CASE --max-blind-steps N [--seed S]  random interleavings of
//                                   all-missing, weight-0-only, failing (+inf,
//                                   too short, undecodable) and informative
//                                   readings, each answer checked against the
//                                   blind-period rule and a replay in this process
//   storm CASE                      sensors messages on two channels that the
//                                   replay's pattern matches, and commands on its
//                                   command channel: one command per sensors
//                                   message, none for the commands
//   jitter CASE --rate HZ [--seed S]  observations at HZ with up to 15 % of a
//                                   period of jitter, not waiting for answers:
//                                   every one answered once, with a status (that
//                                   none was held is the replay's count, in its log)
//   reset-storm CASE                300 resets within 1.5 s: the replay keeps
//                                   answering, at step 0 afterwards
//   lost-set DEMOS.json READINGS.csv [--seed S]  write a demo set of repeated
//                                   demonstrations of one path (for btr calibrate)
//                                   and the readings lost sends (for btr replay): a
//                                   fresh run along the path, off it, back, off again
//   lost DEMOS.json READINGS.csv RECORDS.jsonl [--no-stop]  DEMOS.json calibrated
//                                   by btr calibrate, RECORDS.jsonl btr replay's
//                                   records on it: every status (surprise, lost) is
//                                   btr replay's (lost_statistic a replay's in this
//                                   process); the commands are btr replay's until
//                                   the step it finds lost, zero from it on
//                                   (--no-stop: never) until a resume once tracking
//                                   (refused while lost) or a reset
// Every sub-command prints what it checked and exits non-zero on a mismatch.
#include <getopt.h>
#include <lcm/lcm-cpp.hpp>
#include <btr/btr.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "btr/command_t.hpp"
#include "btr/reset_t.hpp"
#include "btr/sensors_t.hpp"
#include "btr/status_t.hpp"

namespace {

using json = nlohmann::json;
using Row = std::vector<double>;

struct Options {
  std::string sensors = "SENSORS";
  std::string command = "COMMAND";
  std::string status = "BTR_STATUS";
  std::string reset = "BTR_RESET";
  std::string resume = "BTR_RESUME";
  bool keep_going = false;
  bool stop = true;
  bool subset = false;
  double timeout = 0.5;
  double rate = 20.0;
  double min_period = 0.1;
  int max_blind = 20;
  int demo = 0;
  std::uint64_t seed = 1;
  std::vector<std::string> args;  // sub-command and its positional arguments
};

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::int64_t wall_utime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// SPEC §12 tolerance.
bool close_to(double got, double want) { return std::fabs(got - want) <= 1e-9 + 1e-6 * std::fabs(want); }

std::string show(const Row &row) {
  std::ostringstream out;
  out.precision(17);
  out << "[";
  for (std::size_t i = 0; i < row.size(); ++i) out << (i ? ", " : "") << row[i];
  return out.str() + "]";
}

json read_json(const std::string &path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  return json::parse(in);
}

Row to_row(const json &values) {
  Row row;
  for (const json &v : values) row.push_back(v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>());
  return row;
}

std::size_t motor_count(const json &c) {
  std::size_t n = 0;
  for (const json &channel : c["channels"]) n += channel["kind"] == "motor";
  return n;
}

// What the replay sent back, with local receive times.
struct Inbox {
  struct Command {
    double received;
    btr::command_t msg;
  };
  std::vector<Command> commands;
  std::vector<btr::status_t> statuses;

  void on_command(const lcm::ReceiveBuffer *, const std::string &, const btr::command_t *m) {
    commands.push_back({now_s(), *m});
  }
  void on_status(const lcm::ReceiveBuffer *, const std::string &, const btr::status_t *m) {
    statuses.push_back(*m);
  }
  const btr::command_t *command_for(std::int64_t utime) const {
    for (const auto &c : commands)
      if (c.msg.utime == utime) return &c.msg;
    return nullptr;
  }
  const btr::status_t *status_for(std::int64_t utime) const {
    for (const auto &s : statuses)
      if (s.utime == utime) return &s;
    return nullptr;
  }
};

class Robot {
 public:
  explicit Robot(const Options &o) : o_(o) {
    if (!lcm_.good()) throw std::runtime_error("cannot open LCM");
    lcm_.subscribe(o.command, &Inbox::on_command, &inbox_);
    lcm_.subscribe(o.status, &Inbox::on_status, &inbox_);
  }

  // The replay repeats zero commands while it has no sensors: the first one
  // shows that it is up and subscribed.
  void wait_for_replay(double seconds = 10.0) {
    if (!pump_until([&] { return !inbox_.commands.empty(); }, seconds)) {
      throw std::runtime_error("no command from the replay on " + o_.command + " within " + std::to_string(seconds) +
                               " s");
    }
  }

  void send_sensors(std::int64_t utime, const Row &values) {
    btr::sensors_t msg;
    msg.utime = utime;
    msg.count = static_cast<std::int32_t>(values.size());
    msg.values = values;
    lcm_.publish(o_.sensors, &msg);
  }

  void send_reset(std::int64_t utime) {
    btr::reset_t msg;
    msg.utime = utime;
    lcm_.publish(o_.reset, &msg);
  }

  void send_resume(std::int64_t utime) {
    btr::reset_t msg;
    msg.utime = utime;
    lcm_.publish(o_.resume, &msg);
  }

  void send_raw(const std::string &channel, const std::vector<std::uint8_t> &bytes) {
    lcm_.publish(channel, bytes.data(), static_cast<unsigned int>(bytes.size()));
  }

  void send_command(std::int64_t utime, const Row &values) {
    btr::command_t msg;
    msg.utime = utime;
    msg.count = static_cast<std::int32_t>(values.size());
    msg.values = values;
    lcm_.publish(o_.command, &msg);
  }

  // Handles messages until `done()` or `seconds` have passed; returns done().
  template <class Done>
  bool pump_until(Done done, double seconds) {
    const double deadline = now_s() + seconds;
    while (!done()) {
      const double left = deadline - now_s();
      if (left <= 0) return false;
      lcm_.handleTimeout(std::max(1, static_cast<int>(left * 1000)));
    }
    return true;
  }

  // Sends one observation and waits for its command (and status, if `status`).
  const btr::command_t *ask(std::int64_t utime, const Row &values, bool status = true) {
    send_sensors(utime, values);
    pump_until([&] { return inbox_.command_for(utime) && (!status || inbox_.status_for(utime)); }, 3.0);
    return inbox_.command_for(utime);
  }

  Inbox inbox_;

 private:
  const Options &o_;
  lcm::LCM lcm_;
};

int failures = 0;

void fail(const std::string &what) {
  ++failures;
  std::cout << "MISMATCH " << what << "\n";
}

bool is_zero(const btr::command_t &c, std::size_t motors) {
  if (c.values.size() != motors || c.count != static_cast<std::int32_t>(motors)) return false;
  for (double v : c.values)
    if (v != 0.0) return false;
  return true;
}

void check_command(const std::string &where, const btr::command_t &got, const Row &want) {
  if (got.values.size() != want.size()) {
    fail(where + ": command has " + std::to_string(got.values.size()) + " values, want " + std::to_string(want.size()));
    return;
  }
  for (std::size_t j = 0; j < want.size(); ++j) {
    if (!close_to(got.values[j], want[j])) {
      fail(where + ": command " + show(got.values) + ", want " + show(want));
      return;
    }
  }
}

// Feeds CASE's observations one at a time, with utimes first_utime, +1, …, and
// checks every answer against `expected` as a replay started afresh. Returns
// the number of steps answered.
std::size_t play_case(Robot &robot, const json &c, const std::string &path, bool keep_going,
                      std::int64_t first_utime) {
  const std::size_t motors = motor_count(c);
  // Without --keep-going the replay stops stepping once it has finished: later
  // answers are zero commands and the status of the finishing step.
  std::size_t finished_at = c["observations"].size();
  std::size_t steps = 0;
  for (std::size_t k = 0; k < c["observations"].size(); ++k) {
    const json &want = c["expected"][k];
    const std::string where = path + " step " + std::to_string(k);
    const std::int64_t utime = first_utime + static_cast<std::int64_t>(k);
    const btr::command_t *command = robot.ask(utime, to_row(c["observations"][k]));
    const btr::status_t *status = robot.inbox_.status_for(utime);
    if (!command || !status) {
      fail(where + ": no " + (command ? "status" : "command") + " from the replay");
      continue;
    }
    ++steps;
    if (!keep_going && finished_at > k && want["finished"].get<bool>()) finished_at = k;
    const std::size_t step = std::min(k, finished_at);  // the step the status reports
    const json &state = c["expected"][step];
    if (keep_going || k < finished_at) {
      check_command(where, *command, to_row(want["command"]));
    } else if (!is_zero(*command, motors)) {
      fail(where + ": finished, but the command is " + show(command->values) + ", not zero");
    }
    if (status->step != static_cast<std::int64_t>(step)) {
      fail(where + ": status step " + std::to_string(status->step) + ", want " + std::to_string(step));
    }
    if (bool(status->finished) != state["finished"].get<bool>()) {
      fail(where + ": status finished " + std::to_string(status->finished) + ", want " + state["finished"].dump());
    }
    if (!close_to(status->end_probability, state["p_end"].get<double>())) {
      fail(where + ": status end_probability " + std::to_string(status->end_probability) + ", want " +
           state["p_end"].dump());
    }
    // The most likely demonstration, where the expected one is clear.
    const Row p = to_row(state["p_trajectory"]);
    std::size_t best = 0;
    for (std::size_t i = 1; i < p.size(); ++i)
      if (p[i] > p[best]) best = i;
    bool clear = true;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (i != best && p[best] - p[i] < 1e-6) clear = false;
    if (clear && status->likely_demo != static_cast<std::int32_t>(best)) {
      fail(where + ": status likely_demo " + std::to_string(status->likely_demo) + ", want " + std::to_string(best));
    }
  }
  return steps;
}

int golden(const Options &o) {
  const std::string path = o.args.at(1);
  const json c = read_json(path);
  Robot robot(o);
  robot.wait_for_replay();
  const std::size_t steps = play_case(robot, c, path, o.keep_going, 1);
  robot.pump_until([] { return false; }, 0.2);
  std::map<std::int64_t, int> answers;
  for (const auto &cmd : robot.inbox_.commands) ++answers[cmd.msg.utime];
  for (std::size_t k = 1; k <= c["observations"].size(); ++k) {
    if (answers[static_cast<std::int64_t>(k)] > 1) {
      fail("sensors message " + std::to_string(k) + " answered " +
           std::to_string(answers[static_cast<std::int64_t>(k)]) + " times");
    }
  }
  std::cout << path << (o.keep_going ? " (--keep-going)" : "") << ": " << steps << " of "
            << c["observations"].size() << " steps answered, " << failures << " mismatches\n";
  return failures == 0 && steps == c["observations"].size() ? 0 : 1;
}

int reset(const Options &o) {
  const std::string path = o.args.at(1);
  const json c = read_json(path);
  const std::size_t n = c["observations"].size();
  Robot robot(o);
  robot.wait_for_replay();
  const std::size_t first = play_case(robot, c, path + " (first run)", o.keep_going, 1);
  robot.send_reset(wall_utime());
  // The reset travels on its own channel: give the replay time to take it
  // before the next run's first observation.
  robot.pump_until([] { return false; }, 0.3);
  const std::size_t second = play_case(robot, c, path + " (after reset)", o.keep_going, 1000);
  std::cout << path << (o.keep_going ? " (--keep-going)" : "") << ": " << first << " + " << second << " of "
            << n << " + " << n << " steps answered around a reset, " << failures << " mismatches\n";
  return failures == 0 && first == n && second == n ? 0 : 1;
}

int stale(const Options &o) {
  const json c = read_json(o.args.at(1));
  const std::size_t motors = motor_count(c);
  Robot robot(o);
  robot.wait_for_replay();
  const std::size_t count = std::min<std::size_t>(5, c["observations"].size());
  double last_sent = 0;
  std::int64_t last_sent_utime = 0;
  for (std::size_t k = 0; k < count; ++k) {
    if (k > 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // 10 Hz
    last_sent = now_s();
    last_sent_utime = wall_utime();
    if (!robot.ask(static_cast<std::int64_t>(k) + 1, to_row(c["observations"][k]))) {
      fail("no answer to sensors message " + std::to_string(k));
    }
  }
  const std::size_t seen = robot.inbox_.commands.size();
  double answered = -1;
  robot.pump_until(
      [&] {
        for (std::size_t i = seen; i < robot.inbox_.commands.size(); ++i) {
          const auto &c = robot.inbox_.commands[i];
          if (c.msg.utime >= last_sent_utime && is_zero(c.msg, motors)) {
            answered = c.received - last_sent;
            return true;
          }
        }
        return false;
      },
      4 * o.timeout);
  if (answered < 0) {
    fail("no zero command within " + std::to_string(4 * o.timeout) + " s after the sensors stopped");
  } else {
    std::printf("zero command %.3f s after the last sensors message (timeout %.3f s)\n", answered, o.timeout);
    if (answered <= o.timeout) fail("zero command before the sensors were stale");
    if (answered > 2 * o.timeout) fail("zero command later than 2 x timeout");
  }
  return failures == 0 ? 0 : 1;
}

int errors(const Options &o) {
  const json c = read_json(o.args.at(1));
  const std::size_t motors = motor_count(c);
  Robot robot(o);
  robot.wait_for_replay();
  const Row first = to_row(c["observations"][0]);
  const btr::command_t *reply = robot.ask(1, first);
  if (!reply) {
    fail("no answer to the first observation");
    return 1;
  }
  check_command("first observation", *reply, to_row(c["expected"][0]["command"]));

  Row infinite = first;
  infinite[0] = std::numeric_limits<double>::infinity();
  Row wide = first;
  wide.push_back(0.0);
  const Row *bad[] = {&infinite, &wide};
  const char *names[] = {"infinite reading", "one reading too many"};
  for (int b = 0; b < 2; ++b) {
    const std::int64_t utime = 2 + b;
    reply = robot.ask(utime, *bad[b], false);
    if (!reply) {
      fail(std::string(names[b]) + ": no command");
    } else if (!is_zero(*reply, motors)) {
      fail(std::string(names[b]) + ": command " + show(reply->values) + " is not zero");
    }
    robot.pump_until([] { return false; }, 0.1);
    if (robot.inbox_.status_for(utime)) fail(std::string(names[b]) + ": status sent for a failed step");
  }
  // A failed step changes no state: the next observation is step 1.
  reply = robot.ask(4, to_row(c["observations"][1]));
  if (!reply) {
    fail("no answer after the errors");
    return 1;
  }
  check_command("after the errors", *reply, to_row(c["expected"][1]["command"]));
  const btr::status_t *status = robot.inbox_.status_for(4);
  if (!status || status->step != 1) fail("after the errors: status step is not 1");
  std::cout << "error handling: " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

const json &demo_of(const json &c, int demo) {
  if (demo < 0 || static_cast<std::size_t>(demo) >= c["demos"].size()) throw std::runtime_error("no such demo");
  return c["demos"][demo];
}

int teleop(const Options &o) {
  const json c = read_json(o.args.at(1));
  const json &demo = demo_of(c, o.demo);
  Robot robot(o);
  const auto period = std::chrono::duration<double>(1.0 / o.rate);
  auto next = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < demo["sensors"].size(); ++k) {
    const std::int64_t utime = wall_utime();
    robot.send_command(utime, to_row(demo["motors"][k]));
    robot.send_sensors(utime, to_row(demo["sensors"][k]));
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    std::this_thread::sleep_until(next);
  }
  std::cout << "published " << demo["sensors"].size() << " samples of demonstration " << o.demo << "\n";
  return 0;
}

// Reads the CSV written by btr-lcm-record: header, then numbers.
std::vector<Row> read_csv(const std::string &path, std::vector<std::string> &header) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  std::vector<Row> rows;
  bool first = true;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string field;
    Row row;
    while (std::getline(fields, field, ',')) {
      if (first) {
        header.push_back(field);
      } else {
        row.push_back(std::stod(field));
      }
    }
    if (!first) rows.push_back(row);
    first = false;
  }
  return rows;
}

int same_demo(const Options &o) {
  const json c = read_json(o.args.at(1));
  const json &demo = demo_of(c, o.demo);
  std::vector<std::string> header;
  const std::vector<Row> rows = read_csv(o.args.at(2), header);
  std::vector<std::string> want_header{"time"};
  for (const json &channel : c["channels"])
    if (channel["kind"] == "sensor") want_header.push_back(channel["name"]);
  for (const json &channel : c["channels"])
    if (channel["kind"] == "motor") want_header.push_back(channel["name"]);
  if (header != want_header) fail("CSV header does not name the channels in order");

  std::vector<Row> samples;  // sensors then motors, as in a CSV row without its time
  for (std::size_t k = 0; k < demo["sensors"].size(); ++k) {
    Row s = to_row(demo["sensors"][k]);
    const Row m = to_row(demo["motors"][k]);
    s.insert(s.end(), m.begin(), m.end());
    samples.push_back(s);
  }
  auto values = [](const Row &row) { return Row(row.begin() + 1, row.end()); };
  if (o.subset) {
    // Live sampling may fall between a sample's command and its sensors (the
    // teleop publishes the command first): the motors then belong to the next
    // sample.
    const std::size_t ns = header.size() - 1 - motor_count(c);
    if (rows.size() < 2) fail("fewer than 2 rows");
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const Row got = values(rows[r]);
      bool found = false;
      if (got.size() != samples[0].size()) {
        fail("row " + std::to_string(r + 1) + " has " + std::to_string(got.size()) + " values");
        continue;
      }
      for (std::size_t k = 0; k < samples.size() && !found; ++k) {
        for (std::size_t m = k; m < std::min(k + 2, samples.size()) && !found; ++m) {
          found = std::equal(got.begin(), got.begin() + ns, samples[k].begin()) &&
                  std::equal(got.begin() + ns, got.end(), samples[m].begin() + ns);
        }
      }
      if (!found) fail("row " + std::to_string(r + 1) + " " + show(got) + " is no sample of the demo");
    }
  } else {
    if (rows.size() != samples.size()) {
      fail(std::to_string(rows.size()) + " rows, the demonstration has " + std::to_string(samples.size()));
    }
    for (std::size_t r = 0; r < std::min(rows.size(), samples.size()); ++r) {
      if (values(rows[r]) != samples[r]) {
        fail("row " + std::to_string(r + 1) + " " + show(values(rows[r])) + " != sample " + show(samples[r]));
      }
    }
  }
  std::cout << o.args.at(2) << ": " << rows.size() << " rows, " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

int demo_set(const Options &o) {
  const json c = read_json(o.args.at(1));
  json out{{"channels", c["channels"]}, {"params", c["params"]}, {"demos", json::array()}};
  for (std::size_t i = 3; i < o.args.size(); ++i) out["demos"].push_back({{"file", o.args[i]}});
  std::ofstream(o.args.at(2)) << out.dump(2) << "\n";
  return 0;
}


// The encoded bytes of a message.
template <class Msg>
std::vector<std::uint8_t> encode(const Msg &msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

std::vector<std::uint8_t> sensors_bytes(std::int64_t utime, const Row &values) {
  btr::sensors_t msg;
  msg.utime = utime;
  msg.count = static_cast<std::int32_t>(values.size());
  msg.values = values;
  return encode(msg);
}

// Writes `value` big-endian into bytes 16-19, the `count` of sensors_t / command_t.
void forge_count(std::vector<std::uint8_t> &bytes, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) bytes[16 + i] = static_cast<std::uint8_t>(value >> (24 - 8 * i));
}

struct Forgery {
  std::string name;
  std::vector<std::uint8_t> bytes;
  bool keeps_utime;  // the zero command carries the forged message's utime
};

std::vector<Forgery> forgeries(std::int64_t utime, const Row &valid) {
  std::vector<Forgery> out;
  const std::vector<std::uint8_t> good = sensors_bytes(utime, valid);
  for (std::uint32_t count : {0xFFFFFFFFu, 0x80000000u, 0x7FFFFFFFu, 0x10000000u}) {
    std::vector<std::uint8_t> b = good;
    forge_count(b, count);
    out.push_back({"count " + std::to_string(static_cast<std::int32_t>(count)), b, true});
  }
  Row wide = valid;
  wide.push_back(0.5);
  out.push_back({"one value more than the demo set has channels", sensors_bytes(utime, wide), true});
  std::vector<std::uint8_t> b = good;
  forge_count(b, static_cast<std::uint32_t>(valid.size() + 1));  // count one more, payload unchanged
  out.push_back({"count one more than the payload holds", b, true});
  b = good;
  b.resize(b.size() - 3);
  out.push_back({"truncated", b, true});
  b = good;
  b.insert(b.end(), {1, 2, 3, 4, 5, 6, 7, 8});
  out.push_back({"8 bytes of trailing garbage", b, true});
  b = good;
  b[0] ^= 0x5a;
  out.push_back({"foreign type fingerprint", b, false});
  out.push_back({"empty", {}, false});
  out.push_back({"12 bytes", std::vector<std::uint8_t>(good.begin(), good.begin() + 12), false});
  return out;
}

int forged(const Options &o) {
  const json c = read_json(o.args.at(1));
  const std::size_t motors = motor_count(c);
  Robot robot(o);
  robot.wait_for_replay();
  const Row first = to_row(c["observations"][0]);
  const btr::command_t *reply = robot.ask(1, first);
  if (!reply) {
    fail("no answer to the first observation");
    return 1;
  }
  check_command("first observation", *reply, to_row(c["expected"][0]["command"]));

  std::int64_t utime = 100;
  for (const Forgery &f : forgeries(utime, to_row(c["observations"][1]))) {
    ++utime;
    std::vector<std::uint8_t> bytes = f.bytes;
    if (bytes.size() >= 16) {  // a fresh utime per forgery
      for (int i = 0; i < 8; ++i) bytes[8 + i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(utime) >> (56 - 8 * i));
    }
    const std::size_t seen = robot.inbox_.commands.size();
    robot.send_raw(o.sensors, bytes);
    const bool answered = robot.pump_until(
        [&] {
          for (std::size_t i = seen; i < robot.inbox_.commands.size(); ++i) {
            const auto &cmd = robot.inbox_.commands[i].msg;
            if ((!f.keeps_utime || cmd.utime == utime) && is_zero(cmd, motors)) return true;
          }
          return false;
        },
        2.0);
    if (!answered) fail(f.name + ": no zero command");
    if (robot.inbox_.status_for(utime)) fail(f.name + ": status sent for a message that was dropped");
    std::cout << "forged sensors message (" << f.name << "): " << (answered ? "zero command" : "NO zero command")
              << "\n";
  }
  // A forged reset (wrong size) is dropped: the replay is not restarted.
  btr::reset_t reset;
  reset.utime = 7;
  std::vector<std::uint8_t> bad_reset = encode(reset);
  bad_reset.push_back(0);
  robot.send_raw(o.reset, bad_reset);
  robot.send_raw(o.reset, {});
  robot.pump_until([] { return false; }, 0.3);

  // The program is still running and its state unchanged: the next valid
  // observation is step 1.
  reply = robot.ask(1000, to_row(c["observations"][1]));
  if (!reply) {
    fail("no answer after the forged messages");
    return 1;
  }
  check_command("after the forged messages", *reply, to_row(c["expected"][1]["command"]));
  const btr::status_t *status = robot.inbox_.status_for(1000);
  if (!status || status->step != 1) fail("after the forged messages: status step is not 1");
  std::cout << "forged messages: " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

// Teleop traffic with forged messages on both channels between the samples.
int forged_record(const Options &o) {
  const json c = read_json(o.args.at(1));
  const json &demo = demo_of(c, o.demo);
  Robot robot(o);
  const auto period = std::chrono::duration<double>(1.0 / o.rate);
  auto next = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < demo["sensors"].size(); ++k) {
    const std::int64_t utime = wall_utime();
    for (const Forgery &f : forgeries(utime, to_row(demo["sensors"][k]))) {
      robot.send_raw(o.sensors, f.bytes);
      robot.send_raw(o.command, f.bytes);
    }
    robot.send_command(utime, to_row(demo["motors"][k]));
    robot.send_sensors(utime, to_row(demo["sensors"][k]));
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    std::this_thread::sleep_until(next);
  }
  std::cout << "published " << demo["sensors"].size() << " samples of demonstration " << o.demo
            << " among forged messages\n";
  return 0;
}

int flood(const Options &o) {
  const json c = read_json(o.args.at(1));
  Robot robot(o);
  robot.wait_for_replay();
  const Row obs = to_row(c["observations"][0]);
  // 300 messages at about 1 kHz: far above the replay's rate, but paced so that
  // UDP over loopback does not drop them (the replies are read in between).
  const int burst = 300;
  const double start = now_s();
  for (int k = 1; k <= burst; ++k) {
    robot.send_sensors(k, obs);
    robot.pump_until([] { return false; }, 0.001);
  }
  robot.pump_until([&] { return robot.inbox_.status_for(burst) != nullptr; }, 5.0);
  const double took = now_s() - start;
  robot.pump_until([] { return false; }, 0.3);
  std::size_t statuses = robot.inbox_.statuses.size();
  std::int64_t last_step = -1;
  for (const auto &st : robot.inbox_.statuses) last_step = std::max(last_step, st.step);
  std::printf("burst of %d sensors messages in %.3f s: %zu answered (steps 0..%lld), min period %.3f s\n", burst,
              took, statuses, static_cast<long long>(last_step), o.min_period);
  if (!robot.inbox_.status_for(burst)) fail("the latest message of the burst was not answered");
  if (o.min_period > 0) {
    const double allowed = took / o.min_period + 2;
    if (static_cast<double>(statuses) > allowed) {
      fail(std::to_string(statuses) + " steps in " + std::to_string(took) + " s, more than one per min period");
    }
    if (statuses < 2) fail("fewer than 2 steps");
  } else if (statuses != static_cast<std::size_t>(burst)) {
    // Without a limit every message is a step (LCM over loopback may lose a few under a burst).
    if (statuses < static_cast<std::size_t>(burst) * 9 / 10) fail("without a limit, fewer than 90 % of the messages were stepped");
  }
  return failures == 0 ? 0 : 1;
}

int blind(const Options &o) {
  const json c = read_json(o.args.at(1));
  const std::size_t motors = motor_count(c);
  Robot robot(o);
  robot.wait_for_replay();
  const Row missing(to_row(c["observations"][0]).size(), std::numeric_limits<double>::quiet_NaN());
  std::int64_t utime = 1;
  for (int k = 0; k < o.max_blind + 3; ++k, ++utime) {
    const btr::command_t *reply = robot.ask(utime, missing);
    const btr::status_t *status = robot.inbox_.status_for(utime);
    if (!reply || !status) {
      fail("blind step " + std::to_string(k) + ": no answer");
      continue;
    }
    const std::int64_t want_step = std::min(k, o.max_blind - 1);
    if (status->step != want_step) {
      fail("blind step " + std::to_string(k) + ": status step " + std::to_string(status->step) + ", want " +
           std::to_string(want_step));
    }
    if (k >= o.max_blind && !is_zero(*reply, motors)) {
      fail("blind step " + std::to_string(k) + ": command " + show(reply->values) + " is not zero");
    }
  }
  // A reading returns: the replay steps again, from where it stopped.
  const btr::command_t *reply = robot.ask(utime, to_row(c["observations"][0]));
  const btr::status_t *status = robot.inbox_.status_for(utime);
  if (!reply || !status) {
    fail("no answer once readings returned");
  } else if (status->step != o.max_blind) {
    fail("once readings returned: status step " + std::to_string(status->step) + ", want " +
         std::to_string(o.max_blind));
  }
  std::cout << "blind steps (limit " << o.max_blind << "): " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

// The weights of CASE's sensors (SPEC §2: 1 when none is given).
std::vector<double> weights_of(const json &c) {
  std::vector<double> w;
  for (const json &channel : c["channels"])
    if (channel["kind"] == "sensor") w.push_back(channel.contains("weight") ? channel["weight"].get<double>() : 1.0);
  return w;
}

// The blind-period rule end to end, over random interleavings. A period
// informs when its step succeeds with a finite reading of a channel of weight
// > 0; once --max-blind-steps periods in a row have informed nothing, a reading
// that cannot inform gets a zero command and is not stepped; a failing reading
// always gets a zero command (and no status). Every answer is compared with a
// replay of the same demo set in this process, stepped as the rule says.
int blind_mix(const Options &o) {
  const std::string path = o.args.at(1);
  const json c = read_json(path);
  const std::vector<double> weights = weights_of(c);
  const std::size_t ns = weights.size(), motors = motor_count(c);
  btr::Model model = btr::Model::from_file(path);
  btr::Replay twin(model);
  std::vector<double> twin_command(motors);
  std::mt19937_64 random(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<std::size_t> weighing, weightless;
  for (std::size_t k = 0; k < ns; ++k) (weights[k] > 0.0 ? weighing : weightless).push_back(k);
  if (weighing.empty() || weightless.empty()) throw std::runtime_error(path + " needs sensors of weight 0 and > 0");
  const Row first = to_row(c["observations"][0]);

  Robot robot(o);
  robot.wait_for_replay();
  enum Sent { all_missing, weight0, informative, infinite, too_short, undecodable, kinds };
  const char *names[] = {"all missing", "weight-0 only", "informative", "infinite", "too short", "undecodable"};
  std::uint64_t uninformed = 0;
  int counts[kinds] = {};
  std::vector<std::int64_t> no_status;
  const int periods = 150;
  for (int k = 0; k < periods; ++k) {
    const int roll = static_cast<int>(random() % 10);
    const Sent sent = roll < 2 ? all_missing : roll < 5 ? weight0 : roll < 7 ? informative : roll < 8 ? infinite
                                                 : roll < 9 ? too_short : undecodable;
    ++counts[sent];
    Row values(ns, std::numeric_limits<double>::quiet_NaN());
    auto reading = [&](std::size_t channel) {  // a value within the channel's range
      std::size_t seen = 0;
      for (const json &ch : c["channels"]) {
        if (ch["kind"] != "sensor") continue;
        const double lo = ch["min"].get<double>(), hi = ch["max"].get<double>();
        if (seen++ == channel) return lo + unit(random) * (hi - lo);
      }
      return 0.0;
    };
    if (sent == weight0) {
      for (std::size_t ch : weightless) if (random() % 2 == 0 || ch == weightless[0]) values[ch] = reading(ch);
    } else if (sent == informative) {
      const std::size_t ch = weighing[random() % weighing.size()];
      values[ch] = reading(ch);
      for (std::size_t ch = 0; ch < ns; ++ch) if (std::isnan(values[ch]) && random() % 2 == 0) values[ch] = reading(ch);
    } else if (sent == infinite) {
      for (std::size_t ch = 0; ch < ns; ++ch) if (random() % 2 == 0) values[ch] = reading(ch);
      values[random() % ns] = random() % 2 == 0 ? INFINITY : -INFINITY;
    } else if (sent == too_short) {
      values.assign(ns - 1, 0.0);
      for (std::size_t ch = 0; ch + 1 < ns; ++ch) values[ch] = reading(ch);
    }
    bool can_inform = values.size() == ns && sent != undecodable;
    if (can_inform) {
      can_inform = false;
      for (std::size_t ch : weighing) can_inform = can_inform || std::isfinite(values[ch]);
    }
    const bool fails = sent == infinite || sent == too_short || sent == undecodable;
    const bool past = uninformed >= static_cast<std::uint64_t>(o.max_blind);
    const bool attempted = sent != undecodable && (!past || can_inform);
    const bool stepped = attempted && !fails;
    const bool want_zero = fails || !attempted;
    const bool want_status = sent != undecodable && !(attempted && fails);
    const std::int64_t utime = 1 + k;
    const std::string where = "period " + std::to_string(k) + " (" + names[sent] + ", " + std::to_string(uninformed) +
                              " uninformed before, limit " + std::to_string(o.max_blind) + ")";
    const btr::command_t *reply = nullptr;
    if (sent == undecodable) {
      std::vector<std::uint8_t> bytes = sensors_bytes(utime, first);
      forge_count(bytes, 0xFFFFFFFFu);
      robot.send_raw(o.sensors, bytes);
      robot.pump_until([&] { return robot.inbox_.command_for(utime) != nullptr; }, 3.0);
      reply = robot.inbox_.command_for(utime);
    } else {
      reply = robot.ask(utime, values, want_status);
    }
    if (!reply) {
      fail(where + ": no command");
      break;
    }
    if (stepped && twin.try_step(values, twin_command) < 0) fail(where + ": the replay in this process failed");
    if (want_zero) {
      if (!is_zero(*reply, motors)) fail(where + ": command " + show(reply->values) + ", want zero");
    } else {
      check_command(where, *reply, twin_command);
    }
    if (want_status) {
      const btr::status_t *status = robot.inbox_.status_for(utime);
      const std::int64_t want_step = static_cast<std::int64_t>(twin.step_count()) - 1;
      if (!status) {
        fail(where + ": no status");
      } else if (status->step != want_step) {
        fail(where + ": status step " + std::to_string(status->step) + ", want " + std::to_string(want_step) +
             (stepped ? " (stepped)" : " (not stepped)"));
      }
    } else {
      no_status.push_back(utime);
    }
    uninformed = stepped && can_inform ? 0 : uninformed + 1;
  }
  robot.pump_until([] { return false; }, 0.2);
  for (std::int64_t utime : no_status) {
    if (robot.inbox_.status_for(utime)) fail("utime " + std::to_string(utime) + ": a status for a failed period");
  }
  std::cout << "blind periods, " << periods << " random periods (seed " << o.seed << ", limit " << o.max_blind << ";";
  for (int kind = 0; kind < kinds; ++kind) {
    std::cout << " " << counts[kind] << " " << names[kind] << (kind + 1 < kinds ? "," : ")");
  }
  std::cout << ": " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

// Sensors messages on two channels the replay's --sensors pattern matches, and
// foreign commands on its --command channel: exactly one command per sensors
// message, none for anything else, no storm afterwards.
int storm(const Options &o) {
  const json c = read_json(o.args.at(1));
  const std::size_t n = c["observations"].size();
  Robot robot(o);
  robot.wait_for_replay();
  const std::size_t first_command = robot.inbox_.commands.size();
  Options other = o;
  other.sensors = o.args.size() > 2 ? o.args[2] : o.sensors + "_B";
  Robot second(other);
  for (std::size_t k = 0; k < n; ++k) {
    const std::int64_t utime = 1 + static_cast<std::int64_t>(k);
    Robot &from = k % 2 == 0 ? robot : second;
    from.send_command(100000 + utime, Row(motor_count(c), 0.25));  // as if someone else commanded
    from.send_sensors(utime, to_row(c["observations"][k]));
    if (!robot.pump_until([&] { return robot.inbox_.status_for(utime) != nullptr; }, 3.0)) {
      fail("sensors message " + std::to_string(utime) + " on " + (k % 2 == 0 ? o.sensors : other.sensors) +
           ": no answer");
    }
  }
  const double quiet = now_s();
  robot.pump_until([] { return false; }, 1.0);
  std::map<std::int64_t, int> answers;
  std::size_t after = 0, answers_total = 0;
  for (std::size_t i = first_command; i < robot.inbox_.commands.size(); ++i) {
    const auto &cmd = robot.inbox_.commands[i];
    if (cmd.msg.utime >= 1 && cmd.msg.utime <= static_cast<std::int64_t>(n)) {
      ++answers[cmd.msg.utime];
      ++answers_total;
    }
    if (cmd.received > quiet) ++after;
  }
  // The replay's own commands and the foreign ones (utime 100000 + k) are on the
  // command channel too, and this probe hears them all.
  for (std::size_t k = 1; k <= n; ++k) {
    if (answers[static_cast<std::int64_t>(k)] != 1) {
      fail("sensors message " + std::to_string(k) + " answered " +
           std::to_string(answers[static_cast<std::int64_t>(k)]) + " times");
    }
  }
  if (after > 15) fail(std::to_string(after) + " commands in the second after the last message: a storm");
  std::cout << n << " sensors messages on " << o.sensors << " and " << other.sensors << ": " << answers_total
            << " answers, " << after << " commands in the quiet second after; " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

// A sensor publishing at --rate with jitter, which does not wait for answers.
int jitter(const Options &o) {
  const json c = read_json(o.args.at(1));
  const std::size_t n_obs = c["observations"].size();
  Robot robot(o);
  robot.wait_for_replay();
  std::mt19937_64 random(o.seed);
  std::uniform_real_distribution<double> jitter_s(-0.15 / o.rate, 0.15 / o.rate);
  const int messages = 80;
  std::map<std::int64_t, double> sent, planned;
  const double start = now_s() + 0.1;
  for (int k = 0; k < messages; ++k) {
    const double at = start + k / o.rate + jitter_s(random);
    robot.pump_until([] { return false; }, std::max(0.0, at - now_s()));
    const std::int64_t utime = 1 + k;
    planned[utime] = at;
    sent[utime] = now_s();
    robot.send_sensors(utime, to_row(c["observations"][static_cast<std::size_t>(k) % n_obs]));
  }
  robot.pump_until([&] { return robot.inbox_.status_for(messages) != nullptr; }, 3.0);
  robot.pump_until([] { return false; }, 0.2);
  std::map<std::int64_t, int> answers;
  std::vector<double> latency;
  for (const auto &cmd : robot.inbox_.commands) {
    if (sent.count(cmd.msg.utime) && answers[cmd.msg.utime]++ == 0) {
      latency.push_back(cmd.received - sent[cmd.msg.utime]);
    }
  }
  int unanswered = 0, twice = 0, without_status = 0;
  for (const auto &[utime, at] : sent) {
    (void)at;
    unanswered += answers[utime] == 0;
    twice += answers[utime] > 1;
    without_status += robot.inbox_.status_for(utime) == nullptr;
  }
  if (unanswered) fail(std::to_string(unanswered) + " messages unanswered");
  if (twice) fail(std::to_string(twice) + " messages answered twice");
  if (without_status) fail(std::to_string(without_status) + " messages without a status (not stepped)");
  std::sort(latency.begin(), latency.end());
  const double median = latency.empty() ? 0.0 : latency[latency.size() / 2];
  const double most = latency.empty() ? 0.0 : latency.back();
  // Sends that a busy machine made more than a quarter period from their schedule
  // (the jitter drawn included): the step-rate rule promises nothing for those.
  int off_schedule = 0;
  for (const auto &[utime, at] : sent) {
    off_schedule += std::fabs(at - planned[utime]) > 0.25 / o.rate;
  }
  std::printf("%d messages at %.3g Hz with up to +-%.0f ms of jitter: %zu answered, latency median %.2f ms, "
              "max %.2f ms; %d sends off schedule\n",
              messages, o.rate, 150.0 / o.rate, latency.size(), 1e3 * median, 1e3 * most, off_schedule);
  return failures == 0 ? 0 : 1;
}

// 300 resets in about a second and a half between two observations.
int reset_storm(const Options &o) {
  const json c = read_json(o.args.at(1));
  Robot robot(o);
  robot.wait_for_replay();
  const Row obs = to_row(c["observations"][0]);
  for (std::int64_t utime = 1; utime <= 3; ++utime) {
    if (!robot.ask(utime, obs)) fail("no answer before the resets");
  }
  for (int k = 0; k < 300; ++k) {
    robot.send_reset(wall_utime());
    robot.pump_until([] { return false; }, 0.005);
  }
  robot.pump_until([] { return false; }, 0.3);
  const btr::command_t *reply = robot.ask(10, obs);
  const btr::status_t *status = robot.inbox_.status_for(10);
  if (!reply || !status) {
    fail("no answer after the resets");
  } else if (status->step != 0) {
    fail("after the resets: status step " + std::to_string(status->step) + ", want 0");
  }
  std::cout << "300 resets: " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

// ---- the lost stop ------------------------------------------------------------

// Repeated demonstrations of one path (noise a third of sigma), a fresh run along
// it, and readings no demonstration explains: sensor a 8 sigma above the
// demonstrations' highest, b 16 sigma.
constexpr std::size_t kLostLengths[] = {50, 44, 38, 47};
constexpr std::size_t kLostRun = 50;
const Row kOffPath = {0.95, 0.95};

// One run along the path: n samples of sensors (a, b) and motors.
void lost_path(std::size_t n, std::mt19937_64 &rng, json &sensors, json &motors) {
  std::normal_distribution<double> noise(0.0, 0.01);
  const double pi = std::acos(-1.0);
  for (std::size_t t = 0; t < n; ++t) {
    const double u = static_cast<double>(t) / static_cast<double>(n - 1);
    const double a = 0.2 + 0.5 * u + noise(rng);
    const double b = 0.3 + 0.15 * std::sin(pi * u) + noise(rng);
    const double m0 = 0.3 + 0.2 * u + noise(rng);
    const double m1 = 0.5 - 0.3 * u + noise(rng);
    sensors.push_back({a, b});
    motors.push_back({m0, m1});
  }
}

// The readings btr-lcm-probe lost sends, in order, before its reset: the fresh
// run's first 15, 9 off the path (the 9th after a refused resume), its next 30,
// one more after the resume, 8 off the path again: the steps where each part
// starts, and their end.
constexpr std::size_t kLostOff = 15, kLostBack = 24, kLostResumed = 54, kLostAgain = 55, kLostEnd = 63;

std::vector<Row> lost_readings(const json &run) {
  std::vector<Row> out;
  for (std::size_t t = 0; t < 15; ++t) out.push_back(to_row(run[t]));
  for (int k = 0; k < 9; ++k) out.push_back(kOffPath);
  for (std::size_t t = 15; t < 46; ++t) out.push_back(to_row(run[t]));
  for (int k = 0; k < 8; ++k) out.push_back(kOffPath);
  return out;
}

// lost-set DEMOS.json READINGS.csv [--seed S]: the demo set (no lost_threshold:
// btr calibrate sets it) and the readings, as a btr replay observation log.
int lost_set(const Options &o) {
  if (o.args.size() < 3) throw std::runtime_error("usage: btr-lcm-probe lost-set DEMOS.json READINGS.csv");
  std::mt19937_64 rng(o.seed);
  json demos = json::array();
  for (std::size_t n : kLostLengths) {
    json sensors = json::array(), motors = json::array();
    lost_path(n, rng, sensors, motors);
    demos.push_back({{"sensors", sensors}, {"motors", motors}});
  }
  json channels = json::array();
  for (const char *name : {"a", "b"}) {
    channels.push_back({{"name", name}, {"kind", "sensor"}, {"min", 0}, {"max", 1}, {"sigma", 0.03}});
  }
  for (const char *name : {"m0", "m1"}) channels.push_back({{"name", name}, {"kind", "motor"}, {"min", -1}, {"max", 1}});
  std::ofstream(o.args.at(1)) << json({{"channels", channels}, {"demos", demos}, {"params", json::object()}}).dump(1)
                              << "\n";
  json run = json::array(), run_motors = json::array();
  lost_path(kLostRun, rng, run, run_motors);
  std::ofstream csv(o.args.at(2));
  csv << "a,b\n";
  char line[80];
  for (const Row &r : lost_readings(run)) {
    std::snprintf(line, sizeof line, "%.17g,%.17g\n", r[0], r[1]);
    csv << line;
  }
  std::cout << o.args.at(1) << ": " << demos.size() << " demonstrations (seed " << o.seed << "); " << o.args.at(2)
            << ": " << kLostEnd << " readings\n";
  return csv ? 0 : 1;
}

std::vector<Row> read_readings(const std::string &path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  std::getline(in, line);  // the header
  std::vector<Row> out;
  while (std::getline(in, line)) {
    Row row;
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) row.push_back(std::stod(field));
    out.push_back(row);
  }
  return out;
}

std::vector<json> read_records(const std::string &path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<json> out;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) out.push_back(json::parse(line));
  }
  return out;
}

// lost DEMOS.json READINGS.csv RECORDS.jsonl [--no-stop]: DEMOS.json calibrated
// by btr calibrate, RECORDS.jsonl btr replay's records on it and READINGS.csv.
int lost(const Options &o) {
  if (o.args.size() < 4) throw std::runtime_error("usage: btr-lcm-probe lost DEMOS.json READINGS.csv RECORDS.jsonl");
  const std::string path = o.args.at(1);
  const std::vector<Row> readings = read_readings(o.args.at(2));
  const std::vector<json> records = read_records(o.args.at(3));
  const double threshold = read_json(path)["params"].value("lost_threshold", std::nan(""));
  // btr replay's verdict on the calibrated set: tracking along the fresh run, lost
  // off the path, tracking back on it, lost off it again.
  auto first_lost = [&](std::size_t from, std::size_t to, bool state) {
    for (std::size_t k = from; k < to && k < records.size(); ++k) {
      if (records[k]["lost"].get<bool>() == state) return k;
    }
    return std::size_t{0};
  };
  const std::size_t lost_at = first_lost(kLostOff, kLostBack - 1, true);  // lost before the refused resume
  const std::size_t back_at = first_lost(kLostBack, kLostResumed, false);
  const std::size_t again_at = first_lost(kLostAgain, kLostEnd, true);
  bool plan = readings.size() == kLostEnd && records.size() == kLostEnd && std::isfinite(threshold) && lost_at &&
              back_at && again_at;
  for (std::size_t k = 0; plan && k < kLostEnd; ++k) {
    if (records[k]["lost"].get<bool>() != ((k >= lost_at && k < back_at) || k >= again_at)) plan = false;
  }
  if (!plan) {
    fail("btr replay on " + path + " (lost_threshold " + std::to_string(threshold) + ", " +
         std::to_string(records.size()) + " records for " + std::to_string(readings.size()) +
         " readings) does not track the fresh run, find the readings off the path lost, tracking back on it, "
         "lost again");
    return 1;
  }
  btr::Replay mirror(btr::Model::from_file(path));  // its lost_statistic (btr replay prints none)
  Robot robot(o);
  robot.wait_for_replay();
  std::int64_t utime = 1;
  bool stopped = false;
  Row want(2);
  // One reading: the status against btr replay's record (and the mirror's
  // statistic), the command against the rule.
  auto step = [&](const Row &reading, const json &record, const std::string &where) {
    mirror.try_step(reading, want);
    const btr::command_t *command = robot.ask(utime, reading);
    const btr::status_t *status = robot.inbox_.status_for(utime);
    ++utime;
    if (!command || !status) return fail(where + ": no answer");
    const bool lost_now = record["lost"].get<bool>();
    if (lost_now && !stopped && o.stop) stopped = true;
    const double surprise = record["surprise"].get<double>();
    if (!close_to(status->surprise, surprise) || !close_to(status->lost_statistic, mirror.lost_statistic()) ||
        bool(status->lost) != lost_now || mirror.lost() != lost_now || bool(status->stopped_lost) != stopped) {
      fail(where + ": status surprise " + std::to_string(status->surprise) + ", statistic " +
           std::to_string(status->lost_statistic) + ", lost " + std::to_string(status->lost) + ", stopped " +
           std::to_string(status->stopped_lost) + "; want " + std::to_string(surprise) + ", " +
           std::to_string(mirror.lost_statistic()) + ", " + std::to_string(lost_now) + ", " + std::to_string(stopped));
    }
    if (stopped) {
      if (!is_zero(*command, 2)) fail(where + ": stopped for being lost, command " + show(command->values));
    } else {
      check_command(where, *command, to_row(record["command"]));
    }
  };
  auto resume = [&] {
    robot.send_resume(wall_utime());
    robot.pump_until([] { return false; }, 0.2);
  };
  for (std::size_t k = 0; k < kLostEnd; ++k) {
    if (o.stop && k == kLostBack - 1) resume();  // off the path, still lost: refused (the status says stopped)
    if (o.stop && k == kLostResumed) {
      resume();  // back on the path and tracking: the stop lifts
      stopped = false;
    }
    step(readings[k], records[k], path + " step " + std::to_string(k));
    const btr::command_t *answer = robot.inbox_.command_for(utime - 1);
    if (o.stop && k == kLostResumed && (!answer || is_zero(*answer, 2))) {
      fail("after the resume once tracking, no replayed command");
    }
  }
  if (o.stop && !stopped) fail("not stopped again off the path");
  // A reset: the stop lifted, the replay from its start (btr replay's step 0).
  robot.send_reset(wall_utime());
  robot.pump_until([] { return false; }, 0.2);
  mirror.reset();
  stopped = false;
  step(readings[0], records[0], path + " after the reset");
  std::cout << path << (o.stop ? "" : " (--no-stop)") << ": lost_threshold " << threshold
            << " (btr calibrate); btr replay finds it lost at step " << lost_at << ", tracking again at " << back_at
            << ", lost again at " << again_at << "; " << utime - 1 << " answers, " << failures << " mismatches\n";
  return failures == 0 ? 0 : 1;
}

const char *const usage_text =
    "usage: btr-lcm-probe SUBCOMMAND CASE.json [ARGS] [OPTIONS]\n"
    "Test driver of scripts/test-lcm.sh: plays the robot's side against btr-lcm-replay\n"
    "and btr-lcm-record over real LCM.\n"
    "sub-commands: golden, reset, stale, error, forged, flood, blind, blind-mix, storm, jitter,\n"
    "              reset-storm, teleop, forged-record, same-demo, demo-set, lost-set, lost\n"
    "              (see the top of\n"
    "              test/btr_lcm_probe.cpp)\n"
    "options: --sensors/--command/--status/--reset/--resume CHANNEL, --keep-going, --no-stop, --subset,\n"
    "         --timeout S, --rate HZ, --demo I, --min-period S, --max-blind-steps N, --seed S,\n"
    "         --help\n";

Options parse_options(int argc, char **argv) {
  enum {
    sensors = 1, command, status, reset, keep_going, subset, timeout, rate, demo, min_period, max_blind, seed, help,
    resume, no_stop
  };
  const option long_options[] = {{"sensors", required_argument, nullptr, sensors},
                                 {"reset", required_argument, nullptr, reset},
                                 {"command", required_argument, nullptr, command},
                                 {"status", required_argument, nullptr, status},
                                 {"keep-going", no_argument, nullptr, keep_going},
                                 {"subset", no_argument, nullptr, subset},
                                 {"timeout", required_argument, nullptr, timeout},
                                 {"rate", required_argument, nullptr, rate},
                                 {"demo", required_argument, nullptr, demo},
                                 {"min-period", required_argument, nullptr, min_period},
                                 {"max-blind-steps", required_argument, nullptr, max_blind},
                                 {"seed", required_argument, nullptr, seed},
                                 {"help", no_argument, nullptr, help},
                                 {"resume", required_argument, nullptr, resume},
                                 {"no-stop", no_argument, nullptr, no_stop},
                                 {nullptr, 0, nullptr, 0}};
  Options o;
  int c;
  while ((c = getopt_long(argc, argv, "", long_options, nullptr)) != -1) {
    switch (c) {
      case sensors: o.sensors = optarg; break;
      case command: o.command = optarg; break;
      case status: o.status = optarg; break;
      case reset: o.reset = optarg; break;
      case keep_going: o.keep_going = true; break;
      case subset: o.subset = true; break;
      case timeout: o.timeout = std::stod(optarg); break;
      case rate: o.rate = std::stod(optarg); break;
      case demo: o.demo = std::stoi(optarg); break;
      case min_period: o.min_period = std::stod(optarg); break;
      case max_blind: o.max_blind = std::stoi(optarg); break;
      case seed: o.seed = std::stoull(optarg); break;
      case help: std::cout << usage_text; std::exit(0);
      case resume: o.resume = optarg; break;
      case no_stop: o.stop = false; break;
      default: throw std::runtime_error(std::string("bad option (see --help)"));
    }
  }
  for (int i = optind; i < argc; ++i) o.args.push_back(argv[i]);
  if (o.args.size() < 2) throw std::runtime_error("usage: btr-lcm-probe SUBCOMMAND CASE.json ... (see the source)");
  return o;
}

}  // namespace

int main(int argc, char **argv) {
  try {
    const Options o = parse_options(argc, argv);
    const std::string &what = o.args[0];
    if (what == "golden") return golden(o);
    if (what == "reset") return reset(o);
    if (what == "stale") return stale(o);
    if (what == "error") return errors(o);
    if (what == "teleop") return teleop(o);
    if (what == "same-demo") return same_demo(o);
    if (what == "demo-set") return demo_set(o);
    if (what == "forged") return forged(o);
    if (what == "forged-record") return forged_record(o);
    if (what == "flood") return flood(o);
    if (what == "blind") return blind(o);
    if (what == "blind-mix") return blind_mix(o);
    if (what == "storm") return storm(o);
    if (what == "jitter") return jitter(o);
    if (what == "reset-storm") return reset_storm(o);
    if (what == "lost-set") return lost_set(o);
    if (what == "lost") return lost(o);
    throw std::runtime_error("unknown sub-command " + what);
  } catch (const std::exception &e) {
    std::cerr << "btr-lcm-probe: " << e.what() << "\n";
    return 2;
  }
}
