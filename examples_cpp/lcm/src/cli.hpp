// cli.hpp - small pieces shared by the btr LCM programs: command-line values,
// clocks and stop signals.
#pragma once

#include <btr/btr.hpp>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "btr_guards.hpp"

namespace btr_lcm {

// A wrong command line: reported with the usage text, exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parses the value of option `name` as a finite number > 0.
inline double positive_number(const char *name, const char *text) {
  errno = 0;
  char *end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno == ERANGE || !std::isfinite(value) || !(value > 0.0)) {
    throw UsageError(std::string("--") + name + " needs a positive number, got '" + text + "'");
  }
  return value;
}

// Parses the value of option `name` as a whole number >= 0.
inline std::uint64_t count_number(const char *name, const char *text) {
  errno = 0;
  char *end = nullptr;
  const unsigned long long value = std::strtoull(text, &end, 10);
  if (end == text || *end != '\0' || errno == ERANGE || text[0] == '-' || text[0] == '+') {
    throw UsageError(std::string("--") + name + " needs a whole number >= 0, got '" + text + "'");
  }
  return value;
}

// Parses the value of option `name` as a finite number >= 0.
inline double non_negative_number(const char *name, const char *text) {
  errno = 0;
  char *end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno == ERANGE || !std::isfinite(value) || !(value >= 0.0)) {
    throw UsageError(std::string("--") + name + " needs a number >= 0, got '" + text + "'");
  }
  return value;
}

// One long option of a program: --name, or --name VALUE / --name=VALUE.
struct OptionSpec {
  const char *name;
  bool takes_value;
};

// Walks the command line: calls on_option(name, value) for each option in
// order (value nullptr for an option without one). Options are spelt in full
// (no abbreviations); an unknown one is refused with the closest known name;
// "-h" is "--help". Throws UsageError.
template <class OnOption>
void parse_command_line(int argc, char **argv, const std::vector<OptionSpec> &specs, OnOption on_option) {
  std::vector<std::string> known;
  for (const OptionSpec &spec : specs) known.push_back(spec.name);
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "-h") arg = "--help";
    if (arg.size() < 3 || arg.compare(0, 2, "--") != 0) {
      throw UsageError("unexpected argument '" + arg + "'");
    }
    const std::size_t equals = arg.find('=');
    const std::string name = arg.substr(2, equals == std::string::npos ? std::string::npos : equals - 2);
    const OptionSpec *spec = nullptr;
    for (const OptionSpec &s : specs) {
      if (name == s.name) spec = &s;
    }
    if (spec == nullptr) throw UsageError(btr_guards::unknown_name_message("option", name, known, "--"));
    const char *value = nullptr;
    if (spec->takes_value) {
      if (equals != std::string::npos) {
        value = argv[i] + equals + 1;
      } else if (i + 1 < argc) {
        value = argv[++i];
      } else {
        throw UsageError("--" + name + " needs a value");
      }
    } else if (equals != std::string::npos) {
      throw UsageError("--" + name + " takes no value");
    }
    on_option(name, value);
  }
}

// Parses the value of option `name` as a non-empty channel name.
inline std::string channel_name(const char *name, const char *text) {
  if (text[0] == '\0') throw UsageError(std::string("--") + name + " needs a channel name");
  return text;
}

// Seconds from a monotonic clock, for timeouts.
inline double monotonic_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Microseconds since the Unix epoch, the usual LCM `utime`.
inline std::int64_t wall_utime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Set by SIGINT / SIGTERM; the programs' loops poll it.
inline volatile std::sig_atomic_t stop_requested = 0;

inline void request_stop(int) { stop_requested = 1; }

inline void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = request_stop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

}  // namespace btr_lcm
