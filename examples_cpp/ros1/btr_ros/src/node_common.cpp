#include "node_common.hpp"

namespace btr_ros {

std::string demos_param(const ros::NodeHandle &pnh) {
  const std::string path = param<std::string>(pnh, "demos", "");
  if (path.empty()) throw ConfigError("parameter ~demos (path of the demo-set JSON file) is required");
  return path;
}

btr::Model load_demo_set(const std::string &path) {
  try {
    // A robot's configuration names the demo set: its `file` entries may not
    // make the node read files outside the demo set's folder.
    return btr::Model::from_file_confined(path);
  } catch (const btr::Error &e) {
    throw ConfigError(std::string("cannot load the demo set (~demos): ") + e.what());
  }
}

TwistMap read_twist_map(const ros::NodeHandle &pnh, const std::vector<std::string> &motor_names) {
  TwistMap map;
  const std::string linear = param<std::string>(pnh, "twist_linear", "");
  const std::string angular = param<std::string>(pnh, "twist_angular", "");
  if (!linear.empty()) {
    map.linear = static_cast<long>(channel_index(motor_names, linear, "parameter ~twist_linear", "motor"));
  }
  if (!angular.empty()) {
    map.angular = static_cast<long>(channel_index(motor_names, angular, "parameter ~twist_angular", "motor"));
  }
  if (map.linear >= 0 && map.linear == map.angular) {
    throw ConfigError("parameters ~twist_linear and ~twist_angular both name motor channel '" + linear + "'");
  }
  return map;
}

}  // namespace btr_ros
