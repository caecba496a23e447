// Sensor inputs: the `sensors` array topic and the adapters configured in
// ~adapters (LaserScan sectors, Imu roll/pitch), combined into one observation
// vector in the demo set's sensor order.
#pragma once

#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/LaserScan.h>
#include <std_msgs/Float64MultiArray.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace btr_ros {

class SensorInputs {
 public:
  // Called after a message from input `source` has updated the observation.
  using Callback = std::function<void(std::size_t source)>;

  // Reads ~adapters and ~sensor_channels from `pnh`, checks that every sensor
  // channel has exactly one input, and subscribes (topics relative to `nh`).
  // Input 0 is the `sensors` topic when some channels come from it, else the
  // first adapter. Throws ConfigError.
  SensorInputs(ros::NodeHandle &nh, const ros::NodeHandle &pnh, const std::vector<std::string> &sensor_names,
               Callback on_message);

  std::size_t source_count() const { return sources_.size(); }
  const std::string &source_name(std::size_t source) const { return sources_.at(source).name; }
  // Latest value of every sensor channel; NaN until its input delivered it,
  // and NaN for a reading that its input could not compute.
  const std::vector<double> &observation() const { return observation_; }

  // Messages that gave no reading or missing readings, for the diagnostics.
  struct Faults {
    std::uint64_t wrong_width = 0;           // `sensors` arrays of the wrong size, ignored
    std::uint64_t invalid_scans = 0;         // scans whose geometry is unusable: missing readings
    std::uint64_t invalid_orientations = 0;  // IMU quaternions that are no rotation: missing readings
  };
  const Faults &faults() const { return faults_; }

 private:
  struct Sector {
    std::size_t channel;
    double from, to;
  };
  struct Source {
    std::string topic;                 // resolved topic name
    std::string name;                  // "topic '...'", for messages
    std::vector<std::size_t> channels; // observation indices this input writes
    std::vector<Sector> sectors;       // laser sectors
    double clip = 0.0;                 // laser: ranges are clipped here
    std::size_t max_beams = 0;         // laser: a scan with more beams is refused
    long roll = -1, pitch = -1;        // imu: observation indices or -1
    ros::Subscriber subscriber;
  };

  void add_laser(ros::NodeHandle &nh, const XmlRpc::XmlRpcValue &config, const std::string &where);
  void add_imu(ros::NodeHandle &nh, const XmlRpc::XmlRpcValue &config, const std::string &where);
  std::size_t claim(const std::string &channel, const std::string &where);

  void on_array(std::size_t source, const std_msgs::Float64MultiArray::ConstPtr &msg);
  void on_laser(std::size_t source, const sensor_msgs::LaserScan::ConstPtr &msg);
  void on_imu(std::size_t source, const sensor_msgs::Imu::ConstPtr &msg);

  std::vector<std::string> names_;
  std::vector<std::string> owner_;  // which input provides each channel ("" = none yet)
  std::vector<Source> sources_;
  std::vector<double> observation_;
  Callback on_message_;
  Faults faults_;
};

// Human-readable list "a, b, c".
std::string join(const std::vector<std::string> &items);

}  // namespace btr_ros
