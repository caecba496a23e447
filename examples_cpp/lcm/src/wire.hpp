// wire.hpp - checked decoding of the btr LCM messages.
//
// LCM delivers whatever bytes arrive on a channel. The generated decoders
// trust the `count` field: a forged count makes them allocate gigabytes or
// throw. The functions here check the encoded size first (from the layout of
// types/*.lcm: 8-byte type fingerprint, then the fields, big-endian), call the
// generated decoder only on a message of exactly the right size, and catch
// whatever it throws. They never throw themselves.
#pragma once

#include <lcm/lcm-cpp.hpp>

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "btr/command_t.hpp"
#include "btr/reset_t.hpp"
#include "btr/sensors_t.hpp"

namespace btr_lcm {

// Big-endian signed integer of `bytes` bytes at `data`.
inline std::int64_t read_be(const std::uint8_t *data, int bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | data[i];
  if (bytes < 8 && (value >> (8 * bytes - 1)) != 0) value |= ~std::uint64_t{0} << (8 * bytes);  // sign
  return static_cast<std::int64_t>(value);
}

// Size of a message with fingerprint and utime.
constexpr std::size_t kHeaderBytes = 8 + 8;
// Offset of `count` in btr.sensors_t and btr.command_t, and their size without values.
constexpr std::size_t kCountOffset = kHeaderBytes;
constexpr std::size_t kVectorBytes = kHeaderBytes + 4;

// The utime of a message of type Msg whose fingerprint matches, else `fallback`
// (to label the zero command sent for a message that cannot be decoded).
template <class Msg>
std::int64_t peek_utime(const void *data, std::size_t size, std::int64_t fallback) {
  const auto *bytes = static_cast<const std::uint8_t *>(data);
  if (data == nullptr || size < kHeaderBytes) return fallback;
  if (read_be(bytes, 8) != Msg::getHash()) return fallback;
  return read_be(bytes + 8, 8);
}

// Decodes a btr.sensors_t or btr.command_t of at most `max_count` values into
// `msg`. On failure returns false and says why in `why` (`type` names the
// message type in it).
template <class Msg>
bool decode_vector(const void *data, std::size_t size, std::size_t max_count, const char *type, Msg &msg,
                   std::string &why) {
  const auto *bytes = static_cast<const std::uint8_t *>(data);
  if (data == nullptr || size < kVectorBytes) {
    why = std::to_string(size) + " bytes, too short for a " + type + " (at least " +
          std::to_string(kVectorBytes) + ")";
    return false;
  }
  if (read_be(bytes, 8) != Msg::getHash()) {
    why = std::string("not a ") + type + " (type fingerprint does not match)";
    return false;
  }
  const std::int64_t count = read_be(bytes + kCountOffset, 4);
  if (count < 0) {
    why = std::string(type) + " with a negative count (" + std::to_string(count) + ")";
    return false;
  }
  if (static_cast<std::uint64_t>(count) > max_count) {
    why = std::string(type) + " with count " + std::to_string(count) + ", more than the demo set's " +
          std::to_string(max_count) + " such channels";
    return false;
  }
  const std::size_t want = kVectorBytes + 8 * static_cast<std::size_t>(count);
  if (size != want) {
    why = std::string(type) + " with count " + std::to_string(count) + " needs " + std::to_string(want) +
          " bytes, the message has " + std::to_string(size);
    return false;
  }
  try {
    if (msg.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size) ||
        msg.count != static_cast<std::int32_t>(msg.values.size())) {
      why = std::string(type) + " that does not decode";
      return false;
    }
  } catch (const std::exception &e) {
    why = std::string(type) + " that does not decode: " + e.what();
    return false;
  } catch (...) {
    why = std::string(type) + " that does not decode";
    return false;
  }
  return true;
}

// Decodes a btr.reset_t (fingerprint and utime, nothing else).
inline bool decode_reset(const void *data, std::size_t size, btr::reset_t &msg, std::string &why) {
  const auto *bytes = static_cast<const std::uint8_t *>(data);
  if (data == nullptr || size != kHeaderBytes) {
    why = std::to_string(size) + " bytes; a btr.reset_t has " + std::to_string(kHeaderBytes);
    return false;
  }
  if (read_be(bytes, 8) != btr::reset_t::getHash()) {
    why = "not a btr.reset_t (type fingerprint does not match)";
    return false;
  }
  try {
    if (msg.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
      why = "a btr.reset_t that does not decode";
      return false;
    }
  } catch (...) {
    why = "a btr.reset_t that does not decode";
    return false;
  }
  return true;
}

}  // namespace btr_lcm
