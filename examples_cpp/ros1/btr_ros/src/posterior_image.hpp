// posterior_image.hpp - the replay's posterior p(i, τ) as an RGB picture:
// one band of pixel rows per demonstration (top: demonstration 0), one column
// per sample of its time (left: the start), a log colour scale, the most
// likely cell marked. Pure C++ over the C interface, no ROS: the node
// publishes it as a sensor_msgs/Image, its test checks it pixel by pixel.
//
//   btr_ros::PosteriorImage picture(replay);    // the layout, from the replay's demonstrations
//   const btr_ros::Rgb &image = picture.render(replay);  // reuses its buffers
//
// What a pixel shows (SPEC §3): the mass p(I = i) · p(τ | I = i) of the cells
// it covers (a long demonstration set's samples, or a large one's
// demonstrations, are summed into at most max_columns / max_rows pixels),
// relative to the largest pixel: log10 of the ratio over kDecades decades
// mapped on a dark-violet-to-pale-yellow scale (kScale). Black: no mass worth
// showing (below 10^-kDecades of the largest, or none); dark grey: past the
// end of a shorter demonstration; pure green (kMarker): the most likely cell
// (btr_replay_most_likely), framed by a one-pixel border when it is at least
// 3 x 3 pixels (its colour shows inside), else filled.
#pragma once

#include <btr/btr.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace btr_ros {

struct Rgb {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> data;  // row-major, 3 bytes a pixel (rgb8)
  std::array<std::uint8_t, 3> at(std::uint32_t row, std::uint32_t column) const {
    const std::size_t k = 3 * (static_cast<std::size_t>(row) * width + column);
    return {data[k], data[k + 1], data[k + 2]};
  }
};

using Colour = std::array<std::uint8_t, 3>;
constexpr double kDecades = 6.0;
constexpr Colour kNothing = {0, 0, 0};
constexpr Colour kPastEnd = {48, 48, 48};
constexpr Colour kMarker = {0, 255, 0};
// The scale's anchors, from 10^-kDecades of the largest pixel (0) to the largest (1).
constexpr std::array<Colour, 5> kScale = {{{20, 11, 52}, {101, 21, 110}, {188, 55, 84}, {249, 142, 9}, {252, 255, 164}}};

// The colour of position x in [0, 1] on the scale (linear between anchors).
inline Colour scale_colour(double x) {
  x = std::clamp(x, 0.0, 1.0) * (kScale.size() - 1);
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(x), kScale.size() - 2);
  const double f = x - static_cast<double>(k);
  Colour c{};
  for (int j = 0; j < 3; ++j) {
    c[j] = static_cast<std::uint8_t>(std::lround(kScale[k][j] + f * (kScale[k + 1][j] - kScale[k][j])));
  }
  return c;
}

// The colour of a pixel of mass `mass` when the largest is `largest`.
inline Colour mass_colour(double mass, double largest) {
  if (!(mass > 0.0) || !(largest > 0.0)) return kNothing;
  const double decades = std::log10(mass / largest);  // <= 0
  if (decades < -kDecades) return kNothing;
  return scale_colour(1.0 + decades / kDecades);
}

class PosteriorImage {
 public:
  // max_columns / max_rows: the most data columns / demonstration rows before
  // samples / demonstrations are summed; min_width / min_height: smaller
  // pictures are magnified by whole pixels to at least that size.
  explicit PosteriorImage(const btr::Replay &replay, std::size_t max_columns = 1024, std::size_t max_rows = 512,
                          std::size_t min_width = 320, std::size_t min_height = 160)
      : demos_(replay.demo_count()) {
    if (demos_ == 0) throw std::invalid_argument("a posterior picture needs at least one demonstration");
    for (std::size_t i = 0; i < demos_; ++i) {
      lengths_.push_back(btr_replay_demo_length(replay.get(), i));
      longest_ = std::max(longest_, lengths_.back());
    }
    if (longest_ == 0) throw std::invalid_argument("a posterior picture needs a demonstration with samples");
    samples_per_column_ = (longest_ + max_columns - 1) / max_columns;
    demos_per_row_ = (demos_ + max_rows - 1) / max_rows;
    columns_ = (longest_ + samples_per_column_ - 1) / samples_per_column_;
    rows_ = (demos_ + demos_per_row_ - 1) / demos_per_row_;
    column_px_ = std::max<std::size_t>(1, min_width / columns_);
    row_px_ = std::max<std::size_t>(1, min_height / rows_);
    image_.width = static_cast<std::uint32_t>(columns_ * column_px_);
    image_.height = static_cast<std::uint32_t>(rows_ * row_px_);
    image_.data.assign(static_cast<std::size_t>(image_.width) * image_.height * 3, 0);
    mass_.assign(rows_ * columns_, 0.0);
    trajectory_.assign(demos_, 0.0);
    time_.assign(longest_, 0.0);
  }

  // The picture of the replay's posterior now. The replay must be the one (or
  // have the demonstrations of the one) the layout was made from.
  const Rgb &render(const btr::Replay &replay) {
    if (replay.demo_count() != demos_) throw std::invalid_argument("the replay is not the picture's");
    detail_check(btr_replay_trajectory_probabilities(replay.get(), trajectory_.data(), demos_));
    std::fill(mass_.begin(), mass_.end(), 0.0);
    for (std::size_t i = 0; i < demos_; ++i) {
      if (!(trajectory_[i] > 0.0)) continue;
      detail_check(btr_replay_time_distribution(replay.get(), i, time_.data(), lengths_[i]));
      double *row = &mass_[(i / demos_per_row_) * columns_];
      for (std::size_t s = 0; s < lengths_[i]; ++s) row[s / samples_per_column_] += trajectory_[i] * time_[s];
    }
    const double largest = *std::max_element(mass_.begin(), mass_.end());
    for (std::size_t r = 0; r < rows_; ++r) {
      // A band of demonstrations shows past-the-end only where all of them have ended.
      std::size_t band_length = 0;
      for (std::size_t i = r * demos_per_row_; i < std::min(demos_, (r + 1) * demos_per_row_); ++i) {
        band_length = std::max(band_length, lengths_[i]);
      }
      const std::size_t live_columns = (band_length + samples_per_column_ - 1) / samples_per_column_;
      for (std::size_t c = 0; c < columns_; ++c) {
        fill(r, c, c < live_columns ? mass_colour(mass_[r * columns_ + c], largest) : kPastEnd);
      }
    }
    std::size_t demo = 0, sample = 0;
    detail_check(btr_replay_most_likely(replay.get(), &demo, &sample));
    mark(demo / demos_per_row_, sample / samples_per_column_);
    return image_;
  }

  // The data cell (band, column) that demonstration `demo`'s sample `sample` falls in,
  // and the top-left pixel of a cell.
  std::size_t row_of(std::size_t demo) const { return demo / demos_per_row_; }
  std::size_t column_of(std::size_t sample) const { return sample / samples_per_column_; }
  std::size_t row_px() const { return row_px_; }
  std::size_t column_px() const { return column_px_; }
  std::size_t rows() const { return rows_; }
  std::size_t columns() const { return columns_; }

 private:
  static void detail_check(btr_status status) {
    if (status < 0) throw btr::Error(status, std::string("posterior picture: ") + btr_last_error());
  }

  void fill(std::size_t r, std::size_t c, const Colour &colour) {
    for (std::size_t y = r * row_px_; y < (r + 1) * row_px_; ++y) {
      std::uint8_t *p = &image_.data[3 * (y * image_.width + c * column_px_)];
      for (std::size_t x = 0; x < column_px_; ++x, p += 3) std::copy(colour.begin(), colour.end(), p);
    }
  }

  // The marker on cell (r, c): its border, or all of it when too small for one.
  void mark(std::size_t r, std::size_t c) {
    if (column_px_ < 3 || row_px_ < 3) return fill(r, c, kMarker);
    const std::size_t x0 = c * column_px_, x1 = x0 + column_px_ - 1, y0 = r * row_px_, y1 = y0 + row_px_ - 1;
    for (std::size_t y = y0; y <= y1; ++y) {
      for (std::size_t x = x0; x <= x1; ++x) {
        if (y == y0 || y == y1 || x == x0 || x == x1) {
          std::copy(kMarker.begin(), kMarker.end(), &image_.data[3 * (y * image_.width + x)]);
        }
      }
    }
  }

  std::size_t demos_, longest_ = 0;
  std::vector<std::size_t> lengths_;
  std::size_t samples_per_column_ = 1, demos_per_row_ = 1, columns_ = 0, rows_ = 0, column_px_ = 1, row_px_ = 1;
  std::vector<double> mass_, trajectory_, time_;
  Rgb image_;
};

}  // namespace btr_ros
