// channels.hpp - LCM channel patterns. A subscription's channel is a regular
// expression that liblcm matches against whole channel names (it anchors the
// pattern as ^pattern$), so `ROBOT_.*` listens to every channel starting with
// ROBOT_, the program's own output channels included. Since btr.sensors_t and
// btr.command_t have the same layout (and fingerprint), a replay subscribed
// to its own commands steps on each of them and answers with another: a
// storm. The programs refuse such patterns before subscribing.
#pragma once

#include <regex>
#include <string>
#include <vector>

#include "cli.hpp"

namespace btr_lcm {

enum class PatternMatch { no, yes, unreadable };

// Whether the subscription pattern `pattern` matches the whole channel name
// `channel`. liblcm reads patterns with GLib's Perl-like regular expressions;
// here each is read as a POSIX extended and as an ECMAScript expression
// (std::regex, which agree with GLib on the patterns channel names need). It
// matches when a reading that accepts the pattern matches the name;
// `unreadable` when neither dialect accepts the pattern (then it cannot be
// checked, and a program refuses it).
inline PatternMatch pattern_matches(const std::string &pattern, const std::string &channel) {
  bool readable = false;
  for (const auto dialect : {std::regex::extended, std::regex::ECMAScript}) {
    try {
      const std::regex re(pattern, dialect);
      readable = true;
      if (std::regex_match(channel, re)) return PatternMatch::yes;
    } catch (const std::regex_error &) {
    }
  }
  return readable ? PatternMatch::no : PatternMatch::unreadable;
}

// A subscription pattern compiled once, for matching many channel names the way
// pattern_matches does (a name matches when a dialect that accepts the pattern
// matches it whole): btr-lcm-record --log selects a log's events with it, so that
// a pattern means in a log what it means live.
class ChannelPattern {
 public:
  explicit ChannelPattern(const std::string &pattern) {
    for (const auto dialect : {std::regex::extended, std::regex::ECMAScript}) {
      try {
        readings_.emplace_back(pattern, dialect | std::regex::optimize);
      } catch (const std::regex_error &) {
      }
    }
  }
  bool readable() const { return !readings_.empty(); }
  bool matches(const std::string &channel) const {
    for (const auto &re : readings_) {
      if (std::regex_match(channel, re)) return true;
    }
    return false;
  }

 private:
  std::vector<std::regex> readings_;
};

// Refuses, before a program subscribes, the input pattern `pattern` (option
// `option`) when it matches `channel`, the channel of option `other_option`, or
// when it cannot be checked; `hearing` says what the program would then do.
inline void refuse_overlap(const std::string &option, const std::string &pattern, const std::string &other_option,
                           const std::string &channel, const std::string &hearing) {
  switch (pattern_matches(pattern, channel)) {
    case PatternMatch::no: return;
    case PatternMatch::unreadable:
      throw UsageError(option + " '" + pattern + "' is not a regular expression this program can check against " +
                       other_option + "; name the channel, or write the pattern in POSIX extended syntax");
    case PatternMatch::yes:
      throw UsageError(option + " '" + pattern + "' matches " + channel + ", the " + other_option +
                       " channel (LCM channels are regular expressions of whole names): the program would " +
                       hearing + "; use a pattern that leaves it out");
  }
}

}  // namespace btr_lcm
