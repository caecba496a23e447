// Checks of the posterior picture (src/posterior_image.hpp) on generated demo
// sets and replays: every pixel against the posterior read from the library,
// summed and coloured here by the picture's stated rule (bands, columns,
// magnification, log scale, past-the-end grey, the most likely cell framed
// or filled),
// and the time a picture takes beside a replay step. No ROS needed.
// Build: c++ -std=c++17 -Wall -Wextra -Werror -I../src -I../../../../testkit/cpp -IPREFIX/include
//        posterior_image_test.cpp -LPREFIX/lib -lbtr -o posterior_image_test
#include "posterior_image.hpp"

#include "btr_check.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

using btr_check::expect;
using namespace btr_ros;

namespace {

// A demo set of `demos` demonstrations of random lengths in [2, longest]: two
// sensors tracing a demonstration's own curve, one motor.
btr::Model generated(std::mt19937_64 &random, std::size_t demos, std::size_t longest) {
  btr::Model m = btr::Model::from_channels({
      {"a", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.05, 1.0},
      {"b", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.05, 1.0},
      {"m", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0},
  });
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (std::size_t i = 0; i < demos; ++i) {
    const std::size_t length = 2 + random() % (longest - 1);
    const double phase = unit(random), speed = 0.5 + unit(random);
    std::vector<double> sensors, motors;
    for (std::size_t t = 0; t < length; ++t) {
      const double x = static_cast<double>(t) / static_cast<double>(longest);
      sensors.insert(sensors.end(), {std::fmod(phase + speed * x, 1.0), 0.5 + 0.4 * std::sin(6.0 * x + phase)});
      motors.push_back(2.0 * unit(random) - 1.0);
    }
    m.add_demo(sensors, motors, length);
  }
  return m;
}

struct Layout {
  std::size_t per_column, per_row, columns, rows, column_px, row_px;
};

// The layout as the header's comment states it, computed again.
Layout layout_of(const std::vector<std::size_t> &lengths, std::size_t max_columns, std::size_t max_rows,
                 std::size_t min_width, std::size_t min_height) {
  const std::size_t longest = *std::max_element(lengths.begin(), lengths.end());
  Layout l{};
  l.per_column = (longest + max_columns - 1) / max_columns;
  l.per_row = (lengths.size() + max_rows - 1) / max_rows;
  l.columns = (longest + l.per_column - 1) / l.per_column;
  l.rows = (lengths.size() + l.per_row - 1) / l.per_row;
  l.column_px = std::max<std::size_t>(1, min_width / l.columns);
  l.row_px = std::max<std::size_t>(1, min_height / l.rows);
  return l;
}

// Every pixel of `picture` against the replay's posterior. Returns the mismatches.
long check_pixels(const btr::Replay &replay, const Rgb &picture, const Layout &l) {
  const std::size_t n = replay.demo_count();
  std::vector<std::size_t> lengths(n);
  for (std::size_t i = 0; i < n; ++i) lengths[i] = btr_replay_demo_length(replay.get(), i);
  const std::vector<double> p = replay.trajectory_probabilities();
  std::vector<std::vector<double>> cell(l.rows, std::vector<double>(l.columns, 0.0));
  std::vector<std::size_t> band_end(l.rows, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::vector<double> q = replay.time_distribution(i);
    for (std::size_t s = 0; s < q.size(); ++s) cell[i / l.per_row][s / l.per_column] += p[i] * q[s];
    band_end[i / l.per_row] = std::max(band_end[i / l.per_row], lengths[i]);
  }
  double largest = 0.0;
  for (const auto &row : cell) largest = std::max(largest, *std::max_element(row.begin(), row.end()));
  const auto [demo, sample] = replay.most_likely();
  const double floor = largest * std::pow(10.0, -kDecades);
  long mismatches = 0;
  if (picture.width != l.columns * l.column_px || picture.height != l.rows * l.row_px) return 1;
  for (std::uint32_t y = 0; y < picture.height; ++y) {
    for (std::uint32_t x = 0; x < picture.width; ++x) {
      const std::size_t r = y / l.row_px, c = x / l.column_px;
      Colour want;
      const bool framed = l.column_px >= 3 && l.row_px >= 3;
      const bool border = y % l.row_px == 0 || y % l.row_px == l.row_px - 1 || x % l.column_px == 0 ||
                          x % l.column_px == l.column_px - 1;
      if (r == demo / l.per_row && c == sample / l.per_column && (!framed || border)) {
        want = kMarker;
      } else if (c * l.per_column >= band_end[r]) {
        want = kPastEnd;
      } else if (cell[r][c] <= 0.0 || cell[r][c] < floor) {
        want = kNothing;
      } else {
        want = scale_colour(1.0 + std::log10(cell[r][c] / largest) / kDecades);
      }
      const Colour got = picture.at(y, x);
      // log10 of a ratio rounds to within a colour step of the same value
      for (int j = 0; j < 3; ++j) mismatches += std::abs(int(got[j]) - int(want[j])) > 1 ? 1 : 0;
    }
  }
  return mismatches;
}

void generated_pictures(std::uint64_t seed) {
  int cases = 0;
  long mismatches = 0;
  bool marker_unique = true, scale_used = true;
  for (int k = 0; k < 40; ++k) {
    std::mt19937_64 random(seed + static_cast<std::uint64_t>(k));
    // mostly small sets; some long enough, or with enough demonstrations, to be summed
    const bool big = k % 8 == 7;
    const std::size_t demos = big ? 40 + random() % 60 : 1 + random() % 12;
    const std::size_t longest = big ? 200 + random() % 400 : 2 + random() % 120;
    const std::size_t max_columns = big ? 64 + random() % 64 : 1024, max_rows = big ? 8 + random() % 16 : 512;
    btr::Model m = generated(random, demos, longest);
    btr::Replay replay(m);
    std::vector<std::size_t> lengths;
    for (std::size_t i = 0; i < demos; ++i) lengths.push_back(m.demo_length(i));
    PosteriorImage picture(replay, max_columns, max_rows, 320, 160);
    const Layout l = layout_of(lengths, max_columns, max_rows, 320, 160);
    std::vector<double> observation(2), command(1);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const int steps = static_cast<int>(random() % 30);
    for (int t = 0; t <= steps; ++t) {
      if (t > 0) {
        observation = {unit(random), t % 5 == 0 ? std::nan("") : unit(random)};
        replay.try_step(observation, command);
      }
      const Rgb &image = picture.render(replay);
      mismatches += check_pixels(replay, image, l);
      ++cases;
      long green = 0;
      for (std::uint32_t y = 0; y < image.height; ++y)
        for (std::uint32_t x = 0; x < image.width; ++x) green += image.at(y, x) == kMarker ? 1 : 0;
      const bool framed = l.column_px >= 3 && l.row_px >= 3;
      const std::size_t marked = framed ? 2 * (l.column_px + l.row_px) - 4 : l.column_px * l.row_px;
      marker_unique = marker_unique && green == static_cast<long>(marked);
    }
    scale_used = scale_used && picture.rows() == l.rows && picture.columns() == l.columns;
  }
  expect(mismatches == 0, "every pixel of " + std::to_string(cases) + " pictures of generated replays is the " +
                              "posterior's colour (" + std::to_string(mismatches) + " channel values off)");
  expect(marker_unique, "the marker frames (or fills) the most likely cell only");
  expect(scale_used, "the layout is the stated one");
}

void fixed_points() {
  expect(scale_colour(0.0) == kScale.front() && scale_colour(1.0) == kScale.back(), "the scale's ends");
  expect(mass_colour(1.0, 1.0) == kScale.back() && mass_colour(1e-6, 1.0) == kScale.front(),
         "the largest pixel is the top of the scale, 10^-6 of it the bottom");
  expect(mass_colour(1e-7, 1.0) == kNothing && mass_colour(0.0, 1.0) == kNothing, "below the scale: black");
  for (const Colour &c : kScale) expect(c != kMarker && c != kPastEnd && c != kNothing, "the marks are not on the scale");
  bool threw = false;
  try {
    btr::Model empty = btr::Model::from_channels({{"a", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
                                                  {"m", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0}});
    empty.add_demo({0.5, 0.5}, {0.0, 0.0}, 2);
    btr::Replay replay(empty);
    PosteriorImage one(replay);
    const Rgb &image = one.render(replay);
    const auto [demo, sample] = replay.most_likely();
    const std::uint32_t x0 = static_cast<std::uint32_t>(160 * sample);
    expect(demo == 0 && image.width == 320 && image.height == 160 && image.at(0, x0) == kMarker &&
               image.at(159, x0 + 159) == kMarker && image.at(80, x0 + 80) != kMarker &&
               image.at(80, 160 - x0 + 80) != kMarker,
           "one demonstration of two samples: two cells of 160 x 160 px, the most likely one framed");
    std::mt19937_64 random(1);
    btr::Model other = generated(random, 3, 10);
    btr::Replay wrong(other);
    one.render(wrong);
  } catch (const std::invalid_argument &) {
    threw = true;
  }
  expect(threw, "a replay of other demonstrations is refused");
}

// The cost of a picture beside a step, on the e-puck-sized set of the node's
// closed loop (120 demonstrations of about 300 samples, 7 sensors): medians
// of a few hundred of each, printed (a measurement, not a check).
void cost() {
  std::mt19937_64 random(7);
  btr::Model m = generated(random, 120, 300);
  btr::Replay replay(m);
  PosteriorImage picture(replay);
  std::vector<double> observation(2), command(1), step_ns, image_ns;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  using clock = std::chrono::steady_clock;
  for (int k = 0; k < 300; ++k) {
    observation = {unit(random), unit(random)};
    auto t0 = clock::now();
    replay.try_step(observation, command);
    auto t1 = clock::now();
    picture.render(replay);
    auto t2 = clock::now();
    step_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    image_ns.push_back(std::chrono::duration<double, std::nano>(t2 - t1).count());
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2] / 1e3;
  };
  std::printf("cost on 120 x ~300 samples: step median %.1f us, picture median %.1f us\n", median(step_ns),
              median(image_ns));
}

}  // namespace

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "[--cost]",
                                     "Checks of the posterior picture on generated demo sets and replays; --cost "
                                     "also prints a picture's time beside a step's.",
                                     0, 1)) {
    return *status;
  }
  try {
    fixed_points();
    generated_pictures(btr_check::seed(1));
    if (argc > 1 && std::string(argv[1]) == "--cost") cost();
  } catch (const std::exception &e) {
    expect(false, std::string("unexpected exception: ") + e.what());
  }
  return btr_check::finish();
}
