// btr_demo_set.hpp - what the recorders read from a demo-set file (SPEC §9)
// beside the library's loader: the channels without the demonstrations (a
// recorder's demo set may list the file it is about to write). The file is
// read with nlohmann/json and checked by the library itself
// (btr_model_from_json on the channels and parameters alone), so a demo set
// the library refuses is refused here with the library's message. (The
// sensors' weights come from the library: btr::Model::sensor_weights.)
#pragma once

#include <btr/btr.hpp>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace btr_demo_set {

struct Channels {
  std::vector<std::string> sensors;  // sensor channel names, in channel order
  std::vector<std::string> motors;   // motor channel names, in channel order
};

// The channels of the demo-set file `path`, its demonstrations left out.
// Throws std::runtime_error naming the file.
inline Channels channels(const std::string &path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open demo set: " + std::strerror(errno));
  nlohmann::json demo_set;
  try {
    demo_set = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error &e) {
    throw std::runtime_error(path + ": not a JSON demo set: " + e.what());
  }
  if (!demo_set.is_object()) throw std::runtime_error(path + ": a demo set must be a JSON object");
  demo_set["demos"] = nlohmann::json::array();
  Channels out;
  try {
    const btr::Model model = btr::Model::from_json(demo_set.dump());
    out.sensors = model.sensor_names();
    out.motors = model.motor_names();
  } catch (const btr::Error &e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  return out;
}

}  // namespace btr_demo_set
