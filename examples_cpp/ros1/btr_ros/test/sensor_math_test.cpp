// Checks of the sensor adapters' arithmetic (src/sensor_math.hpp) on
// generated scans and quaternions: whatever a driver sends, a channel's
// reading is a missing reading (NaN) or a value the replay can take (a range
// in [0, clip], an angle in [-pi, pi]), never infinite or negative, so a bad
// message can neither fail a step nor pass for a reading. No ROS needed.
// Build: c++ -std=c++17 -Wall -Wextra -Werror -I../src -I../../../../testkit/cpp sensor_math_test.cpp
#include "sensor_math.hpp"

#include "btr_check.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

using btr_check::expect;
using namespace btr_ros;

namespace {

const double inf = std::numeric_limits<double>::infinity();
const double nan = std::numeric_limits<double>::quiet_NaN();

// A fixed scan with its geometry as parameters.
double reading(double range_min, double range_max, const std::vector<float> &ranges, double clip = 3.0) {
  return sector_reading(ranges, -1.0, 0.1, range_min, range_max, -0.5, 0.5, clip, kDefaultMaxBeams);
}

void fixed_cases() {
  const std::vector<float> beams(21, 1.0f);
  expect(reading(0.05, 10.0, beams) == 1.0, "a plain scan: its mean range");
  const std::vector<float> too_close(21, -std::numeric_limits<float>::infinity());
  expect(std::fabs(reading(0.05, 10.0, too_close) - 0.05) < 1e-15, "-inf (too close) counts as range_min");
  expect(reading(0.05, 10.0, std::vector<float>(21, std::numeric_limits<float>::infinity())) == 3.0,
         "+inf (no return) counts as the clipping range");
  // The geometry that must make the scan a missing reading.
  const struct {
    const char *what;
    double range_min, range_max;
  } faults[] = {{"range_min -inf", -inf, 10.0},  {"range_min +inf", inf, inf},   {"range_max +inf", 0.05, inf},
                {"range_max -inf", 0.05, -inf},   {"range_min NaN", nan, 10.0},   {"range_max NaN", 0.05, nan},
                {"negative range_min", -1.0, 10.0}, {"range_max below range_min", 5.0, 1.0}};
  for (const auto &f : faults) {
    expect(scan_fault(-1.0, 0.1, f.range_min, f.range_max, 21, kDefaultMaxBeams) != nullptr,
           std::string(f.what) + ": the scan is refused");
    expect(std::isnan(reading(f.range_min, f.range_max, too_close)), std::string(f.what) + ": a missing reading");
    expect(std::isnan(reading(f.range_min, f.range_max, beams)), std::string(f.what) + ", plain beams: missing too");
  }
  expect(scan_fault(-1.0, 0.1, 0.0, 0.0, 21, kDefaultMaxBeams) == nullptr, "range_min = range_max = 0 is a scan");
  std::vector<float> negative = beams;
  negative[10] = -2.0f;
  expect(reading(0.0, 10.0, negative) == 1.0, "a negative range is discarded");
}

// Generated scans: values drawn from pools that include every hostile value.
void generated(std::uint64_t seed) {
  std::mt19937_64 random(seed);
  const double limits[] = {-inf, inf, nan, -1.0, -1e-300, 0.0, 0.05, 0.2, 1.0, 3.0, 10.0, 1e300};
  const float ranges[] = {-std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                          std::numeric_limits<float>::quiet_NaN(), -1.0f, -0.0f, 0.0f, 0.01f, 0.5f, 2.9f,
                          3.5f, 50.0f, 3e38f};
  const double angles[] = {-inf, inf, nan, -10.0, -3.2, -1.0, 0.0, 0.7, 1e300};
  const double increments[] = {-inf, inf, nan, 0.0, -0.1, 1e-7, 0.01, 0.1, 1.0, 1e300};
  auto pick = [&](const auto &pool) { return pool[random() % (sizeof pool / sizeof pool[0])]; };
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  long bad = 0, faults = 0, readings = 0, missing = 0;
  std::string first_bad;
  const int trials = 200000;
  for (int trial = 0; trial < trials; ++trial) {
    const double range_min = pick(limits), range_max = pick(limits);
    const double angle_min = pick(angles), increment = pick(increments);
    std::vector<float> beams(random() % 40);
    for (float &r : beams) r = random() % 3 == 0 ? pick(ranges) : static_cast<float>(unit(random) * 12.0 - 1.0);
    const double from = unit(random) * 8.0 - 4.0, to = from + 0.01 + unit(random) * 6.27;
    const double clip = 0.1 + unit(random) * 10.0;
    const double v = sector_reading(beams, angle_min, increment, range_min, range_max, from, to, clip, 30);
    const bool fault = scan_fault(angle_min, increment, range_min, range_max, beams.size(), 30) != nullptr;
    faults += fault;
    if (std::isnan(v)) {
      ++missing;
    } else {
      ++readings;
    }
    const bool ok = (std::isnan(v) || (v >= 0.0 && v <= clip)) && (!fault || std::isnan(v));
    if (!ok) {
      ++bad;
      if (first_bad.empty()) {
        char text[200];
        std::snprintf(text, sizeof text, "range_min %g, range_max %g, angle_min %g, increment %g, %zu beams: %g",
                      range_min, range_max, angle_min, increment, beams.size(), v);
        first_bad = text;
      }
    }
  }
  expect(bad == 0, std::to_string(bad) + " of " + std::to_string(trials) +
                       " generated scans gave a reading that is neither missing nor in [0, clip]" +
                       (first_bad.empty() ? "" : "; first: " + first_bad));
  expect(faults > trials / 4 && readings > trials / 50 && missing > trials / 4,
         "the generated scans cover refused, missing and usable readings (" + std::to_string(faults) + " refused, " +
             std::to_string(missing) + " missing, " + std::to_string(readings) + " readings)");

  // Quaternions: a tilt is NaN or an angle, whatever the four numbers.
  const double parts[] = {-inf, inf, nan, 0.0, -0.0, 1e-9, 0.5, -0.7, 1.0, 2.5, 1e300};
  long bad_tilts = 0;
  for (int trial = 0; trial < 100000; ++trial) {
    double q[4];
    for (double &x : q) x = random() % 2 == 0 ? pick(parts) : unit(random) * 2.0 - 1.0;
    const Tilt t = roll_pitch(q[0], q[1], q[2], q[3]);
    const double pi = kTwoPi / 2.0;
    const bool ok = (std::isnan(t.roll) && std::isnan(t.pitch)) ||
                    (std::fabs(t.roll) <= pi && std::fabs(t.pitch) <= pi / 2.0 + 1e-12);
    bad_tilts += !ok;
  }
  expect(bad_tilts == 0, std::to_string(bad_tilts) + " generated quaternions gave a tilt that is neither NaN nor "
                                                      "an angle");
}

}  // namespace

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "",
                                     "Checks of the LaserScan and IMU adapters' arithmetic on generated hostile "
                                     "messages (src/sensor_math.hpp).")) {
    return *status;
  }
  fixed_cases();
  generated(btr_check::seed(3));
  return btr_check::finish();
}
