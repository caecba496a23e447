// Reading and checking the node's parameters; every failure names the parameter.
#pragma once

#include <btr/btr.hpp>
#include <ros/ros.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include <btr_guards.hpp>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace btr_ros {

// A parameter or configuration problem: the node reports it and exits non-zero.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class T> const char *type_name();
template <> inline const char *type_name<bool>() { return "a boolean"; }
template <> inline const char *type_name<double>() { return "a number"; }
template <> inline const char *type_name<int>() { return "an integer"; }
template <> inline const char *type_name<std::string>() { return "a string"; }
template <> inline const char *type_name<std::vector<std::string>>() { return "a list of strings"; }

// ~name, or `fallback` when unset; ConfigError when set with the wrong type.
template <class T> T param(const ros::NodeHandle &pnh, const std::string &name, const T &fallback) {
  if (!pnh.hasParam(name)) return fallback;
  T value;
  if (!pnh.getParam(name, value)) {
    throw ConfigError("parameter ~" + name + " must be " + type_name<T>());
  }
  return value;
}

// A whole number >= 0 of ~name (default `fallback`).
inline int count_param(const ros::NodeHandle &pnh, const std::string &name, int fallback) {
  const int value = param<int>(pnh, name, fallback);
  if (value < 0) throw ConfigError("parameter ~" + name + " must be a whole number >= 0, got " + std::to_string(value));
  return value;
}

// A positive, finite number of ~name (default `fallback`).
inline double positive_param(const ros::NodeHandle &pnh, const std::string &name, double fallback) {
  const double value = param<double>(pnh, name, fallback);
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw ConfigError("parameter ~" + name + " must be a positive number, got " + std::to_string(value));
  }
  return value;
}

// Members of structured parameters (~adapters); `where` names the element.
inline double xml_number(const XmlRpc::XmlRpcValue &value, const std::string &where) {
  if (value.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(value);
  if (value.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(value);
  throw ConfigError(where + " must be a number");
}

inline std::string xml_string(const XmlRpc::XmlRpcValue &value, const std::string &where) {
  if (value.getType() != XmlRpc::XmlRpcValue::TypeString) throw ConfigError(where + " must be a string");
  return static_cast<std::string>(value);
}

inline bool xml_has(const XmlRpc::XmlRpcValue &value, const std::string &member) {
  return value.getType() == XmlRpc::XmlRpcValue::TypeStruct && value.hasMember(member);
}

// Index of `name` in `names` (the demo set's `kind` channels), or ConfigError
// naming `what` and the choices.
inline std::size_t channel_index(const std::vector<std::string> &names, const std::string &name,
                                 const std::string &what, const std::string &kind) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return i;
  }
  std::string choices;
  for (const auto &n : names) choices += (choices.empty() ? "" : ", ") + n;
  throw ConfigError(what + ": '" + name + "' is not a " + kind + " channel of the demo set (" + kind +
                    " channels: " + choices + ")");
}

// Refuses a member of the structure `value` (a ~adapters element) that is not
// in `known`, naming it and the closest known key.
inline void refuse_unknown_keys(const XmlRpc::XmlRpcValue &value, const std::vector<std::string> &known,
                                const std::string &where) {
  if (value.getType() != XmlRpc::XmlRpcValue::TypeStruct) throw ConfigError(where + " must be a map of keys");
  XmlRpc::XmlRpcValue members = value;  // iteration needs a non-const value
  for (auto it = members.begin(); it != members.end(); ++it) {
    bool found = false;
    for (const auto &k : known) found = found || k == it->first;
    if (!found) throw ConfigError(where + ": " + btr_guards::unknown_name_message("key", it->first, known));
  }
}

// The private parameters of the two nodes: those both take, and each one's own.
inline const std::vector<std::string> &shared_params() {
  static const std::vector<std::string> names = {
      "demos", "rate", "step_on_message", "sensor_timeout", "twist_linear", "twist_angular", "autostart",
      "adapters", "sensor_channels", "diagnostic_period", "mode"};
  return names;
}
inline const std::vector<std::string> &replay_only_params() {
  static const std::vector<std::string> names = {"stop_on_finish", "max_blind_steps", "stop_when_lost",
                                                 "posterior_image_rate", "params"};
  return names;
}

// The library's parameters (SPEC §8), as the library lists them
// (btr_param_count / btr_param_name / btr_param_kind): a new row of the
// library's table is a new key of ~params with nothing to change here.
inline std::vector<std::string> library_param_names() {
  std::vector<std::string> names;
  for (const btr::Parameter &p : btr::parameters()) names.push_back(p.name);
  return names;
}

// ~params, a map of SPEC §8 parameters over the demo set's own `params`
// (e.g. `params: {alpha: 0.02, lost_threshold: 4.5}`): each key must be a
// parameter the library lists, each value of its kind (a number for a real,
// a whole number for an integer, a word for a string) and one the library
// accepts; ConfigError naming ~params/KEY otherwise. Applied to `model`
// before a replay is made.
inline void apply_library_params(const ros::NodeHandle &pnh, btr::Model &model) {
  if (!pnh.hasParam("params")) return;
  XmlRpc::XmlRpcValue map;
  pnh.getParam("params", map);
  if (map.getType() != XmlRpc::XmlRpcValue::TypeStruct) {
    throw ConfigError("parameter ~params must be a map of the library's parameters (name: value)");
  }
  const std::vector<btr::Parameter> listed = btr::parameters();
  for (auto it = map.begin(); it != map.end(); ++it) {
    const std::string key = it->first, where = "parameter ~params/" + key;
    const XmlRpc::XmlRpcValue &value = it->second;
    const btr::Parameter *p = nullptr;
    for (const btr::Parameter &q : listed) p = q.name == key ? &q : p;
    if (p == nullptr) {
      throw ConfigError(btr_guards::unknown_name_message("library parameter", key, library_param_names(),
                                                         "~params/"));
    }
    try {
      switch (p->kind) {
        case btr::ParamKind::string:
          model.set_param(key, xml_string(value, where));
          break;
        case btr::ParamKind::integer:
          if (value.getType() != XmlRpc::XmlRpcValue::TypeInt) throw ConfigError(where + " must be a whole number");
          model.set_param(key, static_cast<double>(static_cast<int>(value)));
          break;
        case btr::ParamKind::real: model.set_param(key, xml_number(value, where)); break;
      }
    } catch (const btr::Error &e) {
      throw ConfigError(where + ": " + e.what());
    }
  }
}
inline const std::vector<std::string> &record_only_params() {
  static const std::vector<std::string> names = {"record_path", "teleop_input"};
  return names;
}

// The names of one node: the shared ones and its own.
inline std::vector<std::string> params_of(const std::vector<std::string> &own) {
  std::vector<std::string> names = shared_params();
  names.insert(names.end(), own.begin(), own.end());
  return names;
}

// Refuses private parameters the node does not take: a parameter of the other
// node ("~teleop_input is a parameter of btr_record_node (recording), not of
// btr_node"), or a typo, named with the closest known one: "unknown parameter
// 'sensor_timout'; did you mean 'sensor_timeout'?".
inline void refuse_unknown_params(const std::vector<std::string> &known, const std::vector<std::string> &others,
                                  const std::string &other_node) {
  std::vector<std::string> names;
  if (!ros::param::getParamNames(names)) return;
  const std::string me = ros::this_node::getName();
  const std::string prefix = me + "/";
  for (const auto &full : names) {
    if (full.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string key = full.substr(prefix.size(), full.find('/', prefix.size()) - prefix.size());
    auto has = [&key](const std::vector<std::string> &list) {
      for (const auto &k : list) {
        if (k == key) return true;
      }
      return false;
    };
    if (has(known)) continue;
    if (has(others)) {
      throw ConfigError("parameter ~" + key + " is a parameter of " + other_node + ", not of this node (" + me +
                        "); remove it from this node's configuration");
    }
    throw ConfigError(btr_guards::unknown_name_message("parameter", key, known) + " (private parameter ~" + key +
                      " of " + me + ")");
  }
}

// ~mode, kept from the time one node did both: the node's own mode is
// accepted (and changes nothing), the other names the node to run.
inline void check_mode(const ros::NodeHandle &pnh, const std::string &mine, const std::string &other,
                       const std::string &other_node) {
  const std::string mode = param<std::string>(pnh, "mode", mine);
  if (mode == mine) return;
  if (mode == other) {
    throw ConfigError("parameter ~mode is '" + other + "': " + other + " is the node " + other_node +
                      " (rosrun btr_ros " + other_node + ", or roslaunch btr_ros " + other + ".launch)");
  }
  throw ConfigError("parameter ~mode must be '" + mine + "' for this node, got '" + mode + "' (" + other +
                    ": rosrun btr_ros " + other_node + ")");
}

}  // namespace btr_ros
