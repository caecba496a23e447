// 02_cpp_replay: the C++ wrapper on a demo set and an observation log.
//
//   cpp_replay DEMOS.json OBS.csv
//
// OBS.csv: a header naming sensor channels (any order, extra columns ignored), one row
// per step, an empty field for a missing reading. Prints the command and the most
// likely demonstration at every step.
#include <btr/btr.hpp>

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::vector<std::string> split(const std::string &line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) {
    if (!field.empty() && field.back() == '\r') field.pop_back();
    fields.push_back(field);
  }
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

}  // namespace

int main(int argc, char **argv) {
  const std::string usage = std::string("usage: ") + argv[0] +
                            " DEMOS.json OBS.csv\n"
                            "Replays the observation log OBS.csv (a header naming sensor channels, one row per\n"
                            "step, an empty field for a missing reading) on the demo set DEMOS.json and prints\n"
                            "the command and the most likely demonstration of every step.\n";
  if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::cout << usage;
    return 0;
  }
  if (argc != 3) {
    std::cerr << usage;
    return 2;
  }
  try {
    btr::Model model = btr::Model::from_file(argv[1]);
    btr::Replay replay(model);
    std::ifstream log(argv[2]);
    if (!log) throw std::runtime_error(std::string("cannot open ") + argv[2]);
    std::string line;
    std::getline(log, line);
    // Column of each sensor channel, by name.
    std::vector<std::string> header = split(line);
    std::vector<std::size_t> column;
    for (const auto &name : model.sensor_names()) {
      std::size_t c = 0;
      while (c < header.size() && header[c] != name) ++c;
      if (c == header.size()) throw std::runtime_error(std::string(argv[2]) + ": no column '" + name + "'");
      column.push_back(c);
    }
    std::vector<double> observation(column.size()), command;
    for (int step = 0; std::getline(log, line); ++step) {
      std::vector<std::string> fields = split(line);
      for (std::size_t k = 0; k < column.size(); ++k) {
        const bool missing = column[k] >= fields.size() || fields[column[k]].empty();
        observation[k] = missing ? std::numeric_limits<double>::quiet_NaN() : std::stod(fields[column[k]]);
      }
      const bool finished = replay.step(observation, command);
      std::cout << "step " << step << ":";
      for (double u : command) std::cout << ' ' << u;
      std::cout << "  demo " << replay.most_likely_demo() << (finished ? "  (finished)" : "") << "\n";
    }
  } catch (const btr::Error &e) {
    std::cerr << "btr error " << e.status() << ": " << e.what() << "\n";
    return 1;
  } catch (const std::exception &e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  return 0;
}
