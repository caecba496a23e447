// demo_csv.hpp - writes a demonstration as a demo CSV file (SPEC §9): a header
// naming the columns (a `utime` column, then the demo set's sensor and motor
// channels), then one row per sample. Values are written with 17 significant
// digits so that they read back exactly.
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli.hpp"

namespace btr_lcm {

class DemoCsv {
 public:
  DemoCsv(const std::string &path, const ChannelNames &names) : path_(path) {
    for (const auto *list : {&names.sensors, &names.motors}) {
      for (const auto &name : *list) {
        if (name == "utime") {
          throw std::runtime_error("channel name 'utime' clashes with the time column of the demo CSV");
        }
      }
    }
    file_ = std::fopen(path.c_str(), "w");
    if (!file_) throw std::runtime_error(path + ": cannot create demo CSV: " + std::strerror(errno));
    std::string header = "utime";
    for (const auto *list : {&names.sensors, &names.motors}) {
      for (const auto &name : *list) header += "," + quoted(name);
    }
    header += "\n";
    write(header);
  }

  DemoCsv(const DemoCsv &) = delete;
  DemoCsv &operator=(const DemoCsv &) = delete;
  ~DemoCsv() {
    if (file_) std::fclose(file_);
  }

  // Appends one sample and flushes it, so that an interrupted recording keeps
  // what it had.
  void add(std::int64_t utime, const std::vector<double> &sensors, const std::vector<double> &motors) {
    std::string row = std::to_string(utime);
    char number[32];
    for (const auto *values : {&sensors, &motors}) {
      for (double v : *values) {
        std::snprintf(number, sizeof number, ",%.17g", v);
        row += number;
      }
    }
    row += "\n";
    write(row);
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

 private:
  static std::string quoted(const std::string &name) {
    if (name.find_first_of(",\"\r\n") == std::string::npos) return name;
    std::string out = "\"";
    for (char c : name) {
      if (c == '"') out += '"';
      out += c;
    }
    return out + "\"";
  }

  void write(const std::string &text) {
    if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() || std::fflush(file_) != 0) {
      throw std::runtime_error(path_ + ": cannot write demo CSV: " + std::strerror(errno));
    }
  }

  std::string path_;
  std::FILE *file_ = nullptr;
  std::size_t samples_ = 0;
};

}  // namespace btr_lcm
