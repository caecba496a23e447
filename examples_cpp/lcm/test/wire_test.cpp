// wire_test - checked decoding of the btr LCM messages (src/wire.hpp) on
// generated hostile inputs: every truncation and extension of valid messages,
// every count around the boundaries, foreign fingerprints and random bytes.
// Built with AddressSanitizer and UBSan by CMake (BTR_LCM_TEST_TOOLS); run by
// scripts/test-lcm.sh. Prints "N passed, M failed".
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "btr_check.hpp"
#include "wire.hpp"

using btr_check::expect;

namespace {

template <class Msg>
std::vector<std::uint8_t> encode(const Msg &msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

std::vector<std::uint8_t> sensors(std::size_t n) {
  btr::sensors_t msg;
  msg.utime = 1234567;
  msg.count = static_cast<std::int32_t>(n);
  for (std::size_t i = 0; i < n; ++i) msg.values.push_back(0.25 * static_cast<double>(i) - 1.0);
  return encode(msg);
}

void put_count(std::vector<std::uint8_t> &bytes, std::uint32_t count) {
  for (int i = 0; i < 4; ++i) bytes[16 + i] = static_cast<std::uint8_t>(count >> (24 - 8 * i));
}

// decode_vector must accept exactly the well-formed messages within max_count.
void check(const std::vector<std::uint8_t> &bytes, std::size_t max_count, const std::string &what) {
  btr::sensors_t msg;
  std::string why;
  const bool ok = btr_lcm::decode_vector(bytes.data(), bytes.size(), max_count, "btr.sensors_t", msg, why);
  bool well_formed = bytes.size() >= 20 && btr_lcm::read_be(bytes.data(), 8) == btr::sensors_t::getHash();
  std::int64_t count = well_formed ? btr_lcm::read_be(bytes.data() + 16, 4) : -1;
  well_formed = well_formed && count >= 0 && static_cast<std::uint64_t>(count) <= max_count &&
                bytes.size() == 20 + 8 * static_cast<std::size_t>(count);
  expect(ok == well_formed, what + (ok ? ": accepted" : ": refused (" + why + ")"));
  if (ok) expect(msg.values.size() == static_cast<std::size_t>(count), what + ": values match the count");
  if (!ok) expect(!why.empty(), what + ": a reason is given");
}

}  // namespace

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "",
                                     "Checks of the LCM programs' checked decoding on generated hostile inputs.")) {
    return *status;
  }
  const std::size_t channels = 4;
  // Valid messages of 0..6 values, against a demo set of 4 channels.
  for (std::size_t n = 0; n <= 6; ++n) {
    const std::vector<std::uint8_t> good = sensors(n);
    check(good, channels, "valid with " + std::to_string(n) + " values");
    for (std::size_t cut = 0; cut < good.size(); ++cut) {
      check(std::vector<std::uint8_t>(good.begin(), good.begin() + static_cast<long>(cut)), channels,
            "valid with " + std::to_string(n) + " values cut to " + std::to_string(cut) + " bytes");
    }
    for (std::size_t extra = 1; extra <= 16; ++extra) {
      std::vector<std::uint8_t> longer = good;
      longer.resize(good.size() + extra, 0xab);
      check(longer, channels, std::to_string(extra) + " trailing bytes");
    }
    for (std::uint32_t count : {0u, 1u, 3u, 4u, 5u, 7u, 0x7fffffffu, 0x80000000u, 0xffffffffu, 0xfffffffeu,
                                0x10000000u, 0x1fffffffu, 0x20000000u}) {
      std::vector<std::uint8_t> forged = good;
      put_count(forged, count);
      check(forged, channels, "count forged to " + std::to_string(static_cast<std::int32_t>(count)));
      check(forged, std::numeric_limits<std::size_t>::max(),
            "count forged to " + std::to_string(static_cast<std::int32_t>(count)) + ", no channel cap");
    }
    std::vector<std::uint8_t> foreign = good;
    foreign[3] ^= 0x01;
    check(foreign, channels, "foreign fingerprint");
  }
  check({}, channels, "empty");
  // Random bytes, and random mutations of valid messages.
  std::mt19937_64 random(btr_check::seed(17));
  for (int i = 0; i < 200000; ++i) {
    std::vector<std::uint8_t> bytes;
    if (i % 2 == 0) {
      bytes.resize(random() % 80);
      for (auto &b : bytes) b = static_cast<std::uint8_t>(random());
      if (bytes.size() >= 8 && i % 4 == 0) {  // a real fingerprint, random rest
        const std::vector<std::uint8_t> good = sensors(1);
        std::copy(good.begin(), good.begin() + 8, bytes.begin());
      }
    } else {
      bytes = sensors(random() % 6);
      for (int m = 0, flips = 1 + static_cast<int>(random() % 4); m < flips; ++m) {
        bytes[random() % bytes.size()] ^= static_cast<std::uint8_t>(1u << (random() % 8));
      }
      if (random() % 4 == 0) bytes.resize(random() % (bytes.size() + 9));
    }
    check(bytes, channels, "random input " + std::to_string(i));
  }
  // Resets: exactly fingerprint and utime.
  btr::reset_t reset;
  reset.utime = 42;
  const std::vector<std::uint8_t> good_reset = encode(reset);
  for (std::size_t size = 0; size <= good_reset.size() + 8; ++size) {
    std::vector<std::uint8_t> bytes = good_reset;
    bytes.resize(size, 0);
    btr::reset_t msg;
    std::string why;
    const bool ok = btr_lcm::decode_reset(bytes.data(), bytes.size(), msg, why);
    expect(ok == (size == good_reset.size()), "reset of " + std::to_string(size) + " bytes");
    if (ok) expect(msg.utime == 42, "reset utime");
  }
  // The utime of the zero command answering a message that does not decode.
  std::vector<std::uint8_t> forged = sensors(2);
  put_count(forged, 0xffffffffu);
  expect(btr_lcm::peek_utime<btr::sensors_t>(forged.data(), forged.size(), -1) == 1234567, "utime of a forged count");
  expect(btr_lcm::peek_utime<btr::sensors_t>(forged.data(), 12, -1) == -1, "no utime in 12 bytes");
  return btr_check::finish();
}
