// btr_check.hpp - the harness of the project's C++ test programs (the C++
// wrapper's tests in capi/tests/cpp, the robot programs' rules in
// examples_cpp): counted checks, failures printed with their place, the
// --help text, a seed for generated cases, and the closing line
// "N passed, M failed" that scripts/test-*.sh read. Standard library only.
//
//   int main(int argc, char **argv) {
//     if (auto status = btr_check::usage(argc, argv, "", "Checks of ...")) return *status;
//     btr_check::expect(1 + 1 == 2, "arithmetic");
//     return btr_check::finish();
//   }
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>

namespace btr_check {

struct Tally {
  long passed = 0;
  long failed = 0;
};

inline Tally &tally() {
  static Tally t;
  return t;
}

// Failures printed in full; later ones are counted only (a generated case
// that fails usually fails thousands of times).
constexpr long kShownFailures = 30;

// One check: counted, and printed with its file and line when it fails.
inline bool expect(bool ok, const std::string &what, const char *file = __builtin_FILE(),
                   int line = __builtin_LINE()) {
  Tally &t = tally();
  if (ok) {
    ++t.passed;
  } else {
    ++t.failed;
    if (t.failed <= kShownFailures) {
      const char *base = std::strrchr(file, '/');
      std::printf("FAIL %s:%d: %s\n", base != nullptr ? base + 1 : file, line, what.c_str());
    } else if (t.failed == kShownFailures + 1) {
      std::printf("(further failures are counted, not shown)\n");
    }
  }
  return ok;
}

// True when f() throws an Error (and nothing else).
template <class Error, class F>
bool throws(F f) {
  try {
    f();
  } catch (const Error &) {
    return true;
  } catch (...) {
    return false;
  }
  return false;
}

// The seed of a program's generated cases: BTR_TEST_SEED when set (to replay
// a failure, or to try new cases), else `fallback`. Printed once.
inline std::uint64_t seed(std::uint64_t fallback) {
  static std::optional<std::uint64_t> chosen;
  if (!chosen) {
    const char *text = std::getenv("BTR_TEST_SEED");
    chosen = text != nullptr && text[0] != '\0' ? std::strtoull(text, nullptr, 10) : fallback;
    std::printf("seed %llu (BTR_TEST_SEED)\n", static_cast<unsigned long long>(*chosen));
  }
  return *chosen;
}

// The command line of a test program taking `min_args` to `max_args`
// arguments (default: exactly `min_args`; `args` shows them): --help / -h
// prints the usage and ends with status 0, a wrong number of arguments ends
// with status 2; nothing when the program should run.
inline std::optional<int> usage(int argc, char **argv, const char *args, const char *description,
                                int min_args = 0, int max_args = -1) {
  if (max_args < min_args) max_args = min_args;
  const bool help = argc > 1 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0);
  if (!help && argc - 1 >= min_args && argc - 1 <= max_args) return std::nullopt;
  const char *slash = std::strrchr(argv[0], '/');
  std::printf("usage: %s%s%s\n%s\nPrints \"N passed, M failed\"; exit status 0 when all pass "
              "(BTR_TEST_SEED=N: another seed for the generated cases).\n",
              slash != nullptr ? slash + 1 : argv[0], args[0] != '\0' ? " " : "", args, description);
  return help ? 0 : 2;
}

// Prints "N passed, M failed"; the exit status: 0 when every check passed
// and there was at least one.
inline int finish() {
  const Tally &t = tally();
  std::printf("%ld passed, %ld failed\n", t.passed, t.failed);
  return t.failed == 0 && t.passed > 0 ? 0 : 1;
}

}  // namespace btr_check
