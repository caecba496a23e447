// btr-lcm-record - records a demonstration from LCM traffic as a demo CSV.
//
// Live: subscribes to the robot's btr.sensors_t channel and to the teleop
// btr.command_t channel and, at a fixed rate, writes one sample pairing the
// latest sensors with the latest command.
// Offline (--log): reads an LCM log file written by lcm-logger and writes one
// sample per sensors event, paired with the latest command event before it.
// The CSV columns are named after the channels of the demo set (--demos).
#include <lcm/lcm-cpp.hpp>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "btr/command_t.hpp"
#include "btr/sensors_t.hpp"
#include "btr_demo_csv.hpp"
#include "btr_demo_set.hpp"
#include "channels.hpp"
#include "cli.hpp"
#include "wire.hpp"

namespace {

const char *const usage_text =
    "usage: btr-lcm-record --demos DEMOS.json --output OUT.csv [--sensors CHANNEL] [--command CHANNEL]\n"
    "                      [--rate HZ] [--duration SECONDS] [--timeout SECONDS] [--url URL]\n"
    "       btr-lcm-record --log FILE --demos DEMOS.json --output OUT.csv [--sensors CHANNEL]\n"
    "                      [--command CHANNEL]\n"
    "\n"
    "  --demos DEMOS.json  demo set whose channel names head the CSV columns (its\n"
    "                      demonstrations are not loaded)\n"
    "  --output OUT.csv    demo CSV to write\n"
    "  --sensors CHANNEL   btr.sensors_t channel (default SENSORS)\n"
    "  --command CHANNEL   teleop btr.command_t channel (default COMMAND); both are LCM\n"
    "                      patterns (live and in a log), neither matching the other's name\n"
    "  --log FILE          convert an lcm-logger log file instead of listening live\n"
    "live recording only:\n"
    "  --rate HZ           sampling rate (default 10)\n"
    "  --duration SECONDS  stop after this long (default: until SIGINT or SIGTERM)\n"
    "  --timeout SECONDS   no sample while the sensors are older than this (default 0.5)\n"
    "  --url URL           LCM provider URL (default: LCM_DEFAULT_URL or liblcm's default)\n"
    "  --help              print this text\n"
    "A live message that cannot be decoded or does not fit the demo set is dropped and\n"
    "reported; the recording goes on.\n";

struct Options {
  std::string demos;
  std::string output;
  std::string sensors = "SENSORS";
  std::string command = "COMMAND";
  std::string log;
  std::string url;
  double rate = 10.0;
  double duration = 0.0;  // 0: until a stop signal
  double timeout = 0.5;
  bool live_only_option = false;
};

Options parse_options(int argc, char **argv) {
  const std::vector<btr_lcm::OptionSpec> specs = {
      {"demos", true}, {"output", true},   {"sensors", true}, {"command", true}, {"log", true},
      {"rate", true},  {"duration", true}, {"timeout", true}, {"url", true},     {"help", false}};
  Options o;
  btr_lcm::parse_command_line(argc, argv, specs, [&](const std::string &name, const char *value) {
    if (name == "demos") o.demos = value;
    else if (name == "output") o.output = value;
    else if (name == "sensors") o.sensors = btr_lcm::channel_name("sensors", value);
    else if (name == "command") o.command = btr_lcm::channel_name("command", value);
    else if (name == "log") o.log = value;
    else if (name == "rate") o.rate = btr_lcm::positive_number("rate", value), o.live_only_option = true;
    else if (name == "duration") o.duration = btr_lcm::positive_number("duration", value), o.live_only_option = true;
    else if (name == "timeout") o.timeout = btr_lcm::positive_number("timeout", value), o.live_only_option = true;
    else if (name == "url") o.url = value, o.live_only_option = true;
    else if (name == "help") {
      std::cout << usage_text;
      std::exit(0);
    }
  });
  if (o.demos.empty()) throw btr_lcm::UsageError("--demos DEMOS.json is required");
  if (o.output.empty()) throw btr_lcm::UsageError("--output OUT.csv is required");
  if (!o.log.empty() && o.live_only_option) {
    throw btr_lcm::UsageError("--rate, --duration, --timeout and --url apply to live recording, not to --log");
  }
  if (o.sensors == o.command) {
    throw btr_lcm::UsageError("--sensors and --command are both " + o.sensors +
                              "; each channel carries one message type");
  }
  // The channels are LCM patterns, live and in a log alike: btr.sensors_t and
  // btr.command_t have the same layout, so a pattern that matches the other
  // channel would record one as the other.
  btr_lcm::refuse_overlap("--sensors", o.sensors, "--command", o.command, "record one as the other");
  btr_lcm::refuse_overlap("--command", o.command, "--sensors", o.sensors, "record one as the other");
  return o;
}

// Checks that a decoded message has one value per channel.
void check_width(const std::vector<double> &values, std::size_t channels, const char *type,
                 const std::string &channel, const std::string &where) {
  if (values.size() != channels) {
    throw std::runtime_error(where + ": " + type + " on " + channel + " has " + std::to_string(values.size()) +
                             " values, the demo set has " + std::to_string(channels) + " such channels");
  }
}

bool all_finite(const std::vector<double> &values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// Counts of what did not become a sample, reported at the end.
struct Skipped {
  std::size_t before_command = 0;  // sensors before any command
  std::size_t not_finite = 0;      // a missing (NaN) or infinite value
  std::size_t stale = 0;           // live: sensors older than --timeout

  std::string describe() const {
    std::string out;
    auto add = [&out](std::size_t n, const char *what) {
      if (n == 0) return;
      out += (out.empty() ? "; skipped " : ", ") + std::to_string(n) + " " + what;
    };
    add(before_command, "samples before the first command");
    add(not_finite, "samples with missing or infinite values");
    add(stale, "ticks with stale sensors");
    return out;
  }
};

// ---- offline: an lcm-logger log file ------------------------------------

// Size on disk of one event of the LCM log format: sync word, event number,
// timestamp, channel length and data length, then channel and data.
long event_bytes(const lcm::LogEvent &event) {
  return 4 + 8 + 8 + 4 + 4 + static_cast<long>(event.channel.size()) + event.datalen;
}

struct Sample {
  std::int64_t utime;
  std::vector<double> sensors;
  std::vector<double> motors;
};

int convert_log(const Options &o, const btr_demo_set::Channels &names) {
  struct stat info {};
  if (stat(o.log.c_str(), &info) != 0) {
    throw std::runtime_error(o.log + ": cannot open LCM log: " + std::strerror(errno));
  }
  lcm::LogFile log(o.log, "r");
  if (!log.good()) throw std::runtime_error(o.log + ": cannot open LCM log: " + std::strerror(errno));

  // Events are selected as a live subscription selects messages (channels.hpp).
  const btr_lcm::ChannelPattern sensors_pattern(o.sensors), command_pattern(o.command);
  std::vector<Sample> samples;
  std::optional<std::vector<double>> command;
  Skipped skipped;
  std::size_t events = 0, sensors_events = 0, command_events = 0;
  long end_of_events = 0;  // byte offset just past the last complete event
  while (const lcm::LogEvent *event = log.readNextEvent()) {
    const long position = std::ftell(log.getFilePtr());
    if (position != end_of_events + event_bytes(*event)) {
      throw std::runtime_error(o.log + ": damaged LCM log: unreadable bytes after byte " +
                               std::to_string(end_of_events) + " (before event " + std::to_string(events) + ")");
    }
    end_of_events = position;
    const std::string where = o.log + ": event " + std::to_string(events) + " (byte " +
                              std::to_string(position - event_bytes(*event)) + ")";
    ++events;
    const bool is_command = command_pattern.matches(event->channel);
    const bool is_sensors = sensors_pattern.matches(event->channel);
    if (is_command && is_sensors) {
      throw std::runtime_error(where + ": channel " + event->channel + " matches both --sensors '" + o.sensors +
                               "' and --command '" + o.command + "'; use patterns that tell them apart");
    }
    if (is_command) {
      btr::command_t msg;
      std::string why;
      if (!btr_lcm::decode_vector(event->data, static_cast<std::size_t>(std::max(event->datalen, 0)), SIZE_MAX,
                                  "btr.command_t", msg, why)) {
        throw std::runtime_error(where + ": the message on " + event->channel + " is not a btr.command_t: " + why);
      }
      check_width(msg.values, names.motors.size(), "btr.command_t", event->channel, where);
      command = msg.values;
      ++command_events;
    } else if (is_sensors) {
      btr::sensors_t msg;
      std::string why;
      if (!btr_lcm::decode_vector(event->data, static_cast<std::size_t>(std::max(event->datalen, 0)), SIZE_MAX,
                                  "btr.sensors_t", msg, why)) {
        throw std::runtime_error(where + ": the message on " + event->channel + " is not a btr.sensors_t: " + why);
      }
      check_width(msg.values, names.sensors.size(), "btr.sensors_t", event->channel, where);
      ++sensors_events;
      if (!command) {
        ++skipped.before_command;
      } else if (!all_finite(msg.values) || !all_finite(*command)) {
        ++skipped.not_finite;
      } else {
        samples.push_back({msg.utime, msg.values, *command});
      }
    }
  }
  if (end_of_events != info.st_size) {
    if (events == 0) {
      throw std::runtime_error(o.log + ": not an LCM log file (no complete LCM event in its " +
                               std::to_string(info.st_size) + " bytes)");
    }
    throw std::runtime_error(o.log + ": truncated or damaged LCM log: " + std::to_string(events) +
                             " complete events end at byte " + std::to_string(end_of_events) + " of " +
                             std::to_string(info.st_size));
  }
  if (samples.size() < 2) {
    throw std::runtime_error(o.log + ": " + std::to_string(samples.size()) + " samples from " +
                             std::to_string(sensors_events) + " events on " + o.sensors + " and " +
                             std::to_string(command_events) + " on " + o.command +
                             "; a demonstration needs at least 2" + skipped.describe());
  }

  btr_demo_csv::Writer csv(o.output, names.sensors, names.motors);
  for (const Sample &s : samples) csv.add(s.utime, s.sensors, s.motors);
  csv.close();
  std::cerr << "btr-lcm-record: wrote " << csv.samples() << " samples from " << events << " log events to "
            << o.output << skipped.describe() << "\n";
  return 0;
}

// ---- live ----------------------------------------------------------------

class Recorder {
 public:
  Recorder(const Options &o, const btr_demo_set::Channels &names) : o_(o), names_(names), csv_(o.output, names.sensors, names.motors) {}

  // Handlers run inside liblcm's C code: nothing may throw out of them. The
  // raw bytes are decoded here, checked; a message that does not decode or
  // does not fit the demo set is dropped and reported, and recording goes on.
  void on_sensors(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    try {
      btr::sensors_t msg;
      if (!accept(rbuf, msg, names_.sensors.size(), "btr.sensors_t", o_.sensors)) return;
      sensors_ = msg.values;
      sensors_utime_ = msg.utime;
      sensors_time_ = btr_lcm::monotonic_seconds();
    } catch (...) {
      note_drop("a message on " + o_.sensors + " could not be handled");
    }
  }

  void on_command(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    try {
      btr::command_t msg;
      if (!accept(rbuf, msg, names_.motors.size(), "btr.command_t", o_.command)) return;
      command_ = msg.values;
    } catch (...) {
      note_drop("a message on " + o_.command + " could not be handled");
    }
  }

  // One sampling tick.
  void sample(double now) {
    if (!sensors_) return;
    if (now - sensors_time_ > o_.timeout) {
      ++skipped_.stale;
    } else if (!command_) {
      ++skipped_.before_command;
    } else if (!all_finite(*sensors_) || !all_finite(*command_)) {
      ++skipped_.not_finite;
    } else {
      try {
        csv_.add(sensors_utime_, *sensors_, *command_);
      } catch (const std::invalid_argument &e) {  // a forged utime, far from the first sample's
        note_drop(std::string("a sample was not written: ") + e.what());
      }
    }
  }

  int finish() {
    csv_.close();
    std::cerr << "btr-lcm-record: wrote " << csv_.samples() << " samples to " << o_.output << skipped_.describe()
              << "\n";
    if (dropped_ > 0) {
      std::cerr << "btr-lcm-record: dropped " << dropped_ << " messages that did not decode or fit the demo set"
                << " (the first: " << first_drop_ << ")\n";
    }
    if (csv_.samples() < 2) {
      std::cerr << "btr-lcm-record: a demonstration needs at least 2 samples; is anything publishing on "
                << o_.sensors << " and " << o_.command << "?\n";
      return 1;
    }
    return 0;
  }

 private:
  template <class Msg>
  bool accept(const lcm::ReceiveBuffer *rbuf, Msg &msg, std::size_t channels, const char *type,
              const std::string &channel) {
    std::string why;
    if (!btr_lcm::decode_vector(rbuf->data, rbuf->data_size, SIZE_MAX, type, msg, why)) {
      note_drop("a message on " + channel + " is not a " + type + ": " + why);
      return false;
    }
    if (msg.values.size() != channels) {
      note_drop(std::string(type) + " on " + channel + " has " + std::to_string(msg.values.size()) +
                " values, the demo set has " + std::to_string(channels) + " such channels");
      return false;
    }
    return true;
  }

  // Reports a dropped message, at most once a second.
  void note_drop(const std::string &what) {
    ++dropped_;
    if (first_drop_.empty()) first_drop_ = what;
    std::uint64_t left_out = 0;
    if (drop_log_.due(btr_lcm::monotonic_seconds(), left_out)) {
      std::cerr << "btr-lcm-record: dropped: " << what;
      if (left_out > 0) std::cerr << " (and " << left_out << " more since the last report)";
      std::cerr << "\n";
    }
  }

  const Options &o_;
  const btr_demo_set::Channels &names_;
  btr_demo_csv::Writer csv_;
  std::optional<std::vector<double>> sensors_, command_;
  std::int64_t sensors_utime_ = 0;
  double sensors_time_ = 0.0;
  Skipped skipped_;
  std::uint64_t dropped_ = 0;
  std::string first_drop_;
  btr_guards::Throttle drop_log_{1.0};
};

int record_live(const Options &o, const btr_demo_set::Channels &names) {
  lcm::LCM lcm(o.url);
  if (!lcm.good()) {
    throw std::runtime_error("cannot open LCM (url '" + (o.url.empty() ? "default" : o.url) +
                             "'); is there a multicast route (224.0.0.0/4)?");
  }
  Recorder recorder(o, names);
  lcm.subscribe(o.sensors, &Recorder::on_sensors, &recorder);
  lcm.subscribe(o.command, &Recorder::on_command, &recorder);
  btr_lcm::install_stop_handlers();
  std::cerr << "btr-lcm-record: recording " << o.sensors << " and " << o.command << " at " << o.rate
            << " Hz to " << o.output << "\n";

  const double period = 1.0 / o.rate;
  const double start = btr_lcm::monotonic_seconds();
  double next_tick = start + period;
  while (!btr_lcm::stop_requested) {
    const double now = btr_lcm::monotonic_seconds();
    if (o.duration > 0.0 && now - start >= o.duration) break;
    if (now >= next_tick) {
      recorder.sample(now);
      next_tick += period;
      if (next_tick < now) next_tick = now + period;  // fell behind: do not catch up in a burst
      continue;
    }
    const int wait_ms = std::max(1, static_cast<int>((next_tick - now) * 1000.0));
    if (lcm.handleTimeout(wait_ms) < 0 && !btr_lcm::stop_requested) throw std::runtime_error("LCM receive failed");
  }
  return recorder.finish();
}

}  // namespace

int main(int argc, char **argv) {
  try {
    const Options options = parse_options(argc, argv);
    const btr_demo_set::Channels names = btr_demo_set::channels(options.demos);
    return options.log.empty() ? record_live(options, names) : convert_log(options, names);
  } catch (const btr_lcm::UsageError &e) {
    std::cerr << "btr-lcm-record: " << e.what() << "\n\n" << usage_text;
    return 2;
  } catch (const std::exception &e) {
    std::cerr << "btr-lcm-record: " << e.what() << "\n";
    return 1;
  } catch (...) {
    std::cerr << "btr-lcm-record: unexpected failure\n";
    return 1;
  }
}
