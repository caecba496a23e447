// btr_demo_set.hpp - what the robot programs read from a demo-set file (SPEC
// §9) beside the library's loader: the channels without the demonstrations
// (a recorder's demo set may list the file it is about to write), and the
// sensors' weights (SPEC §2), which the C interface does not report. The
// channels are read with nlohmann/json and checked by the library itself
// (btr_model_from_json on the channels and parameters alone), so a demo set
// the library refuses is refused here with the library's message.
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
  std::vector<double> weights;       // each sensor's weight (1 where none is given)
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
  // The library accepted the channels: each is an object with a name and a
  // kind, and a sensor's weight, when given, is a number >= 0.
  for (const nlohmann::json &channel : demo_set.at("channels")) {
    if (channel.at("kind") != "sensor") continue;
    if (!channel.contains("weight")) {
      out.weights.push_back(1.0);
    } else if (channel.at("weight").is_number()) {
      out.weights.push_back(channel.at("weight").get<double>());
    } else {
      throw std::runtime_error(path + ": the weight of sensor channel " + channel.at("name").dump() +
                               " is not a number");
    }
  }
  if (out.weights.size() != out.sensors.size()) {
    throw std::runtime_error(path + ": " + std::to_string(out.weights.size()) +
                             " sensor channels read, the library has " + std::to_string(out.sensors.size()));
  }
  return out;
}

// The weights of `model`'s sensors, read from the demo-set file `path` it was
// loaded from; std::runtime_error when the file's sensor channels are not the
// model's (the file changed in between).
inline std::vector<double> sensor_weights(const std::string &path, const btr::Model &model) {
  const Channels c = channels(path);
  if (c.sensors != model.sensor_names()) {
    throw std::runtime_error(path + ": its sensor channels are not those of the demo set loaded (was it changed?)");
  }
  return c.weights;
}

}  // namespace btr_demo_set
