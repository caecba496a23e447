#include "inputs.hpp"

#include <cmath>

#include "params.hpp"
#include "sensor_math.hpp"

namespace btr_ros {

std::string join(const std::vector<std::string> &items) {
  std::string out;
  for (const auto &item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

SensorInputs::SensorInputs(ros::NodeHandle &nh, const ros::NodeHandle &pnh,
                           const std::vector<std::string> &sensor_names, Callback on_message)
    : names_(sensor_names),
      owner_(sensor_names.size()),
      observation_(sensor_names.size(), NAN),
      on_message_(std::move(on_message)) {
  // Adapters first, so that the channels left over go to the `sensors` topic.
  std::vector<Source> adapters;
  if (pnh.hasParam("adapters")) {
    XmlRpc::XmlRpcValue list;
    pnh.getParam("adapters", list);
    if (list.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      throw ConfigError("parameter ~adapters must be a list of adapter descriptions");
    }
    for (int i = 0; i < list.size(); ++i) {
      const std::string where = "~adapters[" + std::to_string(i) + "]";
      const XmlRpc::XmlRpcValue &config = list[i];
      if (!xml_has(config, "type")) {
        throw ConfigError(where + " needs a 'type' (laser_sectors or imu_tilt)");
      }
      const std::string type = xml_string(config["type"], where + ".type");
      if (type == "laser_sectors") {
        add_laser(nh, config, where);
      } else if (type == "imu_tilt") {
        add_imu(nh, config, where);
      } else {
        throw ConfigError(where + ".type must be laser_sectors or imu_tilt, got '" + type + "'; did you mean '" +
                          btr_guards::closest_name(type, {"laser_sectors", "imu_tilt"}) + "'?");
      }
    }
  }

  // The `sensors` topic: ~sensor_channels, or every channel no adapter provides.
  std::vector<std::string> array_channels;
  if (pnh.hasParam("sensor_channels")) {
    array_channels = param<std::vector<std::string>>(pnh, "sensor_channels", {});
  } else {
    for (std::size_t k = 0; k < names_.size(); ++k) {
      if (owner_[k].empty()) array_channels.push_back(names_[k]);
    }
  }
  if (!array_channels.empty()) {
    Source array;
    array.topic = nh.resolveName("sensors");
    array.name = "topic '" + array.topic + "'";
    for (const auto &channel : array_channels) array.channels.push_back(claim(channel, "~sensor_channels"));
    sources_.insert(sources_.begin(), std::move(array));
  }

  std::vector<std::string> uncovered;
  for (std::size_t k = 0; k < names_.size(); ++k) {
    if (owner_[k].empty()) uncovered.push_back(names_[k]);
  }
  if (!uncovered.empty()) {
    throw ConfigError("sensor channels without an input: " + join(uncovered) +
                      " (list them in ~sensor_channels or produce them with ~adapters)");
  }

  // Subscribe once every source has its final index.
  for (std::size_t s = 0; s < sources_.size(); ++s) {
    Source &src = sources_[s];
    if (!src.sectors.empty()) {
      src.subscriber = nh.subscribe<sensor_msgs::LaserScan>(
          src.topic, 10, [this, s](const sensor_msgs::LaserScan::ConstPtr &msg) { on_laser(s, msg); });
    } else if (src.roll >= 0 || src.pitch >= 0) {
      src.subscriber = nh.subscribe<sensor_msgs::Imu>(
          src.topic, 10, [this, s](const sensor_msgs::Imu::ConstPtr &msg) { on_imu(s, msg); });
    } else {
      src.subscriber = nh.subscribe<std_msgs::Float64MultiArray>(
          src.topic, 10, [this, s](const std_msgs::Float64MultiArray::ConstPtr &msg) { on_array(s, msg); });
    }
  }
}

std::size_t SensorInputs::claim(const std::string &channel, const std::string &where) {
  std::size_t k = channel_index(names_, channel, where, "sensor");
  if (!owner_[k].empty()) {
    throw ConfigError(where + ": sensor channel '" + channel + "' is already provided by " + owner_[k]);
  }
  owner_[k] = where;
  return k;
}

void SensorInputs::add_laser(ros::NodeHandle &nh, const XmlRpc::XmlRpcValue &config, const std::string &where) {
  refuse_unknown_keys(config, {"type", "topic", "max_range", "max_beams", "sectors"}, where + " (laser_sectors)");
  Source src;
  const std::string topic = xml_has(config, "topic") ? xml_string(config["topic"], where + ".topic") : "scan";
  src.topic = nh.resolveName(topic);
  src.name = "topic '" + src.topic + "'";
  if (!xml_has(config, "max_range")) throw ConfigError(where + " (laser_sectors) needs 'max_range' (m)");
  src.clip = xml_number(config["max_range"], where + ".max_range");
  if (!(src.clip > 0.0) || !std::isfinite(src.clip)) {
    throw ConfigError(where + ".max_range must be a positive number of metres");
  }
  src.max_beams = kDefaultMaxBeams;
  if (xml_has(config, "max_beams")) {
    const XmlRpc::XmlRpcValue &beams = config["max_beams"];
    if (beams.getType() != XmlRpc::XmlRpcValue::TypeInt || static_cast<int>(beams) < 1) {
      throw ConfigError(where + ".max_beams must be a whole number >= 1");
    }
    src.max_beams = static_cast<std::size_t>(static_cast<int>(beams));
  }
  if (!xml_has(config, "sectors") || config["sectors"].getType() != XmlRpc::XmlRpcValue::TypeArray ||
      config["sectors"].size() == 0) {
    throw ConfigError(where + " (laser_sectors) needs 'sectors', a list of {channel, from, to}");
  }
  const XmlRpc::XmlRpcValue &sectors = config["sectors"];
  for (int j = 0; j < sectors.size(); ++j) {
    const std::string w = where + ".sectors[" + std::to_string(j) + "]";
    const XmlRpc::XmlRpcValue &sector = sectors[j];
    refuse_unknown_keys(sector, {"channel", "from", "to"}, w);
    for (const char *key : {"channel", "from", "to"}) {
      if (!xml_has(sector, key)) throw ConfigError(w + " needs '" + key + "'");
    }
    Sector sec;
    sec.from = xml_number(sector["from"], w + ".from");
    sec.to = xml_number(sector["to"], w + ".to");
    if (!(sec.to > sec.from) || sec.to - sec.from > kTwoPi + 1e-9) {
      throw ConfigError(w + ": 'to' must be greater than 'from' by at most 2 pi (radians, counter-clockwise)");
    }
    sec.channel = claim(xml_string(sector["channel"], w + ".channel"), w + ".channel");
    src.channels.push_back(sec.channel);
    src.sectors.push_back(sec);
  }
  sources_.push_back(std::move(src));
}

void SensorInputs::add_imu(ros::NodeHandle &nh, const XmlRpc::XmlRpcValue &config, const std::string &where) {
  refuse_unknown_keys(config, {"type", "topic", "roll", "pitch"}, where + " (imu_tilt)");
  Source src;
  const std::string topic = xml_has(config, "topic") ? xml_string(config["topic"], where + ".topic") : "imu";
  src.topic = nh.resolveName(topic);
  src.name = "topic '" + src.topic + "'";
  if (xml_has(config, "roll")) {
    src.roll = static_cast<long>(claim(xml_string(config["roll"], where + ".roll"), where + ".roll"));
    src.channels.push_back(static_cast<std::size_t>(src.roll));
  }
  if (xml_has(config, "pitch")) {
    src.pitch = static_cast<long>(claim(xml_string(config["pitch"], where + ".pitch"), where + ".pitch"));
    src.channels.push_back(static_cast<std::size_t>(src.pitch));
  }
  if (src.channels.empty()) throw ConfigError(where + " (imu_tilt) needs 'roll' and/or 'pitch' channel names");
  sources_.push_back(std::move(src));
}

void SensorInputs::on_array(std::size_t source, const std_msgs::Float64MultiArray::ConstPtr &msg) {
  const Source &src = sources_[source];
  if (msg->data.size() != src.channels.size()) {
    ++faults_.wrong_width;
    std::vector<std::string> expected;
    for (std::size_t k : src.channels) expected.push_back(names_[k]);
    ROS_WARN_THROTTLE(1.0, "%s: message with %zu values ignored, expected %zu (%s)", src.name.c_str(),
                      msg->data.size(), src.channels.size(), join(expected).c_str());
    return;
  }
  for (std::size_t j = 0; j < src.channels.size(); ++j) observation_[src.channels[j]] = msg->data[j];
  on_message_(source);
}

void SensorInputs::on_laser(std::size_t source, const sensor_msgs::LaserScan::ConstPtr &msg) {
  const Source &src = sources_[source];
  const char *fault = scan_fault(msg->angle_min, msg->angle_increment, msg->range_min, msg->range_max,
                                 msg->ranges.size(), src.max_beams);
  if (fault != nullptr) {
    // A missing reading for every sector of this scan (not the previous scan's values).
    ++faults_.invalid_scans;
    ROS_WARN_THROTTLE(1.0, "%s: unusable scan (%s, %zu beams): a missing reading for its sectors", src.name.c_str(),
                      fault, msg->ranges.size());
    for (const Sector &sec : src.sectors) observation_[sec.channel] = NAN;
  } else {
    for (const Sector &sec : src.sectors) {
      observation_[sec.channel] = sector_reading(msg->ranges, msg->angle_min, msg->angle_increment, msg->range_min,
                                                 msg->range_max, sec.from, sec.to, src.clip, src.max_beams);
    }
  }
  on_message_(source);
}

void SensorInputs::on_imu(std::size_t source, const sensor_msgs::Imu::ConstPtr &msg) {
  const Source &src = sources_[source];
  if (msg->orientation_covariance[0] == -1.0) {
    ROS_WARN_THROTTLE(1.0, "%s: the IMU reports no orientation (orientation_covariance[0] = -1); ignored",
                      src.name.c_str());
    return;
  }
  const Tilt tilt = roll_pitch(msg->orientation.x, msg->orientation.y, msg->orientation.z, msg->orientation.w);
  if (std::isnan(tilt.roll)) {
    ++faults_.invalid_orientations;
    ROS_WARN_THROTTLE(1.0, "%s: orientation (%g, %g, %g, %g) is no rotation (norm outside [%g, %g]): a missing "
                      "reading", src.name.c_str(), msg->orientation.x, msg->orientation.y, msg->orientation.z,
                      msg->orientation.w, kMinQuaternionNorm, kMaxQuaternionNorm);
  }
  if (src.roll >= 0) observation_[static_cast<std::size_t>(src.roll)] = tilt.roll;
  if (src.pitch >= 0) observation_[static_cast<std::size_t>(src.pitch)] = tilt.pitch;
  on_message_(source);
}

}  // namespace btr_ros
