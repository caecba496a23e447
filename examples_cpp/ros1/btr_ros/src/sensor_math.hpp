// Pure functions turning raw robot sensors into BTR sensor channels.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace btr_ros {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// Angle of `angle` measured counter-clockwise from `from`, in [0, 2*pi).
inline double angle_from(double angle, double from) {
  double d = std::fmod(angle - from, kTwoPi);
  return d < 0.0 ? d + kTwoPi : d;
}

// Mean range over the beams of a laser scan whose angle lies on the arc that
// goes counter-clockwise from `from` to `to` (radians, 0 < to - from <= 2 pi),
// every range clipped at `clip` (> 0). Following sensor_msgs/LaserScan: +inf
// (no return) counts as `clip`, -inf (too close) as `range_min`; NaN and
// finite values outside [range_min, range_max] are discarded, and so is any
// beam whose range would still not be a distance (negative or not finite: a
// scan that scan_fault() refuses). NaN when the arc holds no usable beam;
// otherwise a value in [0, clip].
inline double sector_mean(const std::vector<float> &ranges, double angle_min, double angle_increment,
                          double range_min, double range_max, double from, double to, double clip) {
  const double width = to - from;
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const double angle = angle_min + static_cast<double>(i) * angle_increment;
    if (angle_from(angle, from) > width + 1e-9) continue;
    double r = ranges[i];
    if (std::isnan(r)) continue;
    if (std::isinf(r)) {
      r = r > 0 ? clip : range_min;
    } else if (r < range_min || r > range_max) {
      continue;
    }
    if (!(r >= 0.0) || !std::isfinite(r)) continue;
    sum += std::min(r, clip);
    ++count;
  }
  return count == 0 ? NAN : std::min(sum / static_cast<double>(count), clip);  // (the division may round up)
}

// Beams per scan above which a scan is refused (a real scanner has a few
// thousand; the cost of a scan is beams x sectors). Adapter key max_beams.
constexpr std::size_t kDefaultMaxBeams = 100000;

// Why a scan's geometry is unusable, or nullptr when it is fine: angle_min or
// angle_increment not finite, a zero angle_increment, range_min or range_max
// not finite (NaN or infinite), a negative range_min, range_max below
// range_min, no beams, or more than `max_beams` beams. Such a scan is a
// missing reading for every sector it feeds.
inline const char *scan_fault(double angle_min, double angle_increment, double range_min, double range_max,
                              std::size_t beams, std::size_t max_beams) {
  if (!std::isfinite(angle_min)) return "angle_min is not finite";
  if (!std::isfinite(angle_increment)) return "angle_increment is not finite";
  if (angle_increment == 0.0) return "angle_increment is zero";
  if (!std::isfinite(range_min) || !std::isfinite(range_max)) return "range_min or range_max is not finite";
  if (range_min < 0.0) return "range_min is negative";
  if (range_max < range_min) return "range_max is below range_min";
  if (beams == 0) return "no beams";
  if (beams > max_beams) return "more beams than max_beams";
  return nullptr;
}

// The reading of one sector of a scan, as the node feeds it to the replay:
// NaN (a missing reading) for a scan that scan_fault() refuses or an arc
// without a usable beam, otherwise the sector's mean range, in [0, clip].
inline double sector_reading(const std::vector<float> &ranges, double angle_min, double angle_increment,
                             double range_min, double range_max, double from, double to, double clip,
                             std::size_t max_beams) {
  if (scan_fault(angle_min, angle_increment, range_min, range_max, ranges.size(), max_beams) != nullptr) return NAN;
  return sector_mean(ranges, angle_min, angle_increment, range_min, range_max, from, to, clip);
}

// Quaternions with a norm in [kMinQuaternionNorm, kMaxQuaternionNorm] are
// normalised (drivers round, and some publish float32); outside it (zero,
// NaN, infinite, or far from a rotation) the orientation is a missing reading.
constexpr double kMinQuaternionNorm = 0.5;
constexpr double kMaxQuaternionNorm = 2.0;

struct Tilt {
  double roll;
  double pitch;
};

// Roll and pitch (radians, Z-Y-X Euler convention as in tf) of the rotation
// given by quaternion (x, y, z, w), normalised first; NaN for a quaternion
// whose norm is outside [kMinQuaternionNorm, kMaxQuaternionNorm] or not finite.
inline Tilt roll_pitch(double x, double y, double z, double w) {
  const double n = std::sqrt(x * x + y * y + z * z + w * w);
  if (!(n >= kMinQuaternionNorm && n <= kMaxQuaternionNorm)) return {NAN, NAN};
  x /= n;
  y /= n;
  z /= n;
  w /= n;
  const double roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  const double pitch = std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0));
  return {roll, pitch};
}

}  // namespace btr_ros
