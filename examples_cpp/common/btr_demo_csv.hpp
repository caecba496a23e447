// btr_demo_csv.hpp - how the middleware recorders (the ROS 1 node in record
// mode, btr-lcm-record) write a demonstration as a demo CSV (SPEC §9), so that
// both write the same file for the same samples:
//   - a header row: `time`, then the demo set's sensor channels, then its motor
//     channels, each in the demo set's order;
//   - one row per sample: `time` in seconds since the recording's first sample,
//     to the microsecond (six decimals, exact), then the values with 17
//     significant digits (%.17g), so that they read back exactly;
//   - a field holding a comma, a double quote or a line break is quoted, its
//     quotes doubled (RFC 4180);
//   - a channel named `time` is refused: the loader matches columns by name,
//     so it would read the time column as that channel;
//   - values must be finite (the loader refuses the rest).
// Standard library only.
#pragma once

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace btr_demo_csv {

// The name of the time column.
inline const char *time_column() { return "time"; }

// `name` as a CSV field: as it is, or quoted with its quotes doubled.
inline std::string field(const std::string &name) {
  if (name.find_first_of(",\"\r\n") == std::string::npos) return name;
  std::string out = "\"";
  for (char c : name) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

// Throws std::invalid_argument when a channel cannot be a column of a demo CSV.
inline void check_names(const std::vector<std::string> &sensors, const std::vector<std::string> &motors) {
  for (const auto *names : {&sensors, &motors}) {
    for (const auto &name : *names) {
      if (name == time_column()) {
        throw std::invalid_argument(std::string("channel name '") + time_column() +
                                    "' clashes with the time column of the demo CSV");
      }
    }
  }
}

// The header row, with its line break.
inline std::string header(const std::vector<std::string> &sensors, const std::vector<std::string> &motors) {
  check_names(sensors, motors);
  std::string out = time_column();
  for (const auto *names : {&sensors, &motors}) {
    for (const auto &name : *names) out += "," + field(name);
  }
  return out + "\n";
}

// Seconds to whole microseconds (the unit of the time column).
inline std::int64_t microseconds(double seconds) { return std::llround(seconds * 1e6); }

// A time in microseconds as seconds with six decimals, exactly: -1500000 is "-1.500000".
inline std::string seconds_field(std::int64_t us) {
  const bool negative = us < 0;
  // the magnitude as unsigned, so that INT64_MIN has one too
  const std::uint64_t magnitude = negative ? 0 - static_cast<std::uint64_t>(us) : static_cast<std::uint64_t>(us);
  char text[40];
  std::snprintf(text, sizeof text, "%s%" PRIu64 ".%06" PRIu64, negative ? "-" : "", magnitude / 1000000,
                magnitude % 1000000);
  return text;
}

// A value with 17 significant digits; throws std::invalid_argument when it is not finite.
inline std::string number(double v) {
  if (!std::isfinite(v)) throw std::invalid_argument("a demo CSV holds finite numbers only");
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// One row, with its line break: the time (microseconds since the first
// sample), then the sensor and motor values.
inline std::string row(std::int64_t us, const std::vector<double> &sensors, const std::vector<double> &motors) {
  std::string out = seconds_field(us);
  for (const auto *values : {&sensors, &motors}) {
    for (double v : *values) out += "," + number(v);
  }
  return out + "\n";
}

// A demo CSV being written: the header on creation, then one row per `add`,
// flushed at once so that an interrupted recording keeps what it had.
class Writer {
 public:
  // Creates (or truncates) `path` and writes the header. Throws
  // std::invalid_argument for a channel named `time`, std::runtime_error when
  // the file cannot be created or written.
  Writer(const std::string &path, const std::vector<std::string> &sensors, const std::vector<std::string> &motors)
      : path_(path), sensors_(sensors.size()), motors_(motors.size()) {
    const std::string first = header(sensors, motors);
    file_ = std::fopen(path.c_str(), "w");
    if (!file_) throw std::runtime_error(path + ": cannot create demo CSV: " + std::strerror(errno));
    write(first);
  }

  Writer(const Writer &) = delete;
  Writer &operator=(const Writer &) = delete;
  ~Writer() {
    if (file_) std::fclose(file_);
  }

  // Appends the sample taken at `us` microseconds (of any clock; the column
  // counts from the first sample). Throws std::invalid_argument for a sample
  // of the wrong width, with a value that is not finite or a time more than
  // 2^63 µs from the first sample's (nothing is written then), and
  // std::runtime_error when writing fails.
  void add(std::int64_t us, const std::vector<double> &sensors, const std::vector<double> &motors) {
    if (sensors.size() != sensors_ || motors.size() != motors_) {
      throw std::invalid_argument("sample of " + std::to_string(sensors.size()) + " sensor and " +
                                  std::to_string(motors.size()) + " motor values for a demo CSV of " +
                                  std::to_string(sensors_) + " and " + std::to_string(motors_));
    }
    const std::int64_t first = samples_ == 0 ? us : first_us_;
    if ((first < 0 && us > INT64_MAX + first) || (first > 0 && us < INT64_MIN + first)) {
      throw std::invalid_argument("sample time " + std::to_string(us) + " us is out of range of the first sample's (" +
                                  std::to_string(first) + " us)");
    }
    write(row(us - first, sensors, motors));
    first_us_ = first;
    ++samples_;
  }

  // Closes the file; reports a failed write (a full disk, say).
  void close() {
    if (!file_) return;
    const int status = std::fclose(file_);
    file_ = nullptr;
    if (status != 0) throw std::runtime_error(path_ + ": cannot write demo CSV: " + std::strerror(errno));
  }

  std::size_t samples() const { return samples_; }
  const std::string &path() const { return path_; }

 private:
  void write(const std::string &text) {
    if (!file_) throw std::runtime_error(path_ + ": demo CSV already closed");
    if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() || std::fflush(file_) != 0) {
      throw std::runtime_error(path_ + ": cannot write demo CSV: " + std::strerror(errno));
    }
  }

  std::string path_;
  std::size_t sensors_, motors_;
  std::FILE *file_ = nullptr;
  std::size_t samples_ = 0;
  std::int64_t first_us_ = 0;
};

}  // namespace btr_demo_csv
