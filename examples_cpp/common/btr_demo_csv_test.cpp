// Checks of the demo CSV rules in btr_demo_csv.hpp.
// Build: c++ -std=c++17 -Wall -Wextra -Werror -I../../testkit/cpp btr_demo_csv_test.cpp -o btr_demo_csv_test
// Run: btr_demo_csv_test [FOLDER] (FOLDER, default the current one, receives a scratch file).
#include "btr_demo_csv.hpp"

#include "btr_check.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

using btr_check::expect;
using btr_check::throws;

namespace {

std::string read(const std::string &path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}
}  // namespace

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "[FOLDER]",
                                     "Checks of the demo CSV rules in btr_demo_csv.hpp (header, quoting, time column, "
                                     "numbers); FOLDER receives a scratch file.",
                                     0, 1)) {
    return *status;
  }
  const std::string arg = argc > 1 ? argv[1] : ".";
  using namespace btr_demo_csv;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();

  // Header and quoting.
  expect(header({"left", "right"}, {"v", "w"}) == "time,left,right,v,w\n", "time, then sensors, then motors");
  expect(field("plain name") == "plain name", "a name without comma, quote or line break stays as it is");
  expect(field("a,b") == "\"a,b\"", "a comma is quoted");
  expect(field("say \"hi\"") == "\"say \"\"hi\"\"\"", "quotes are doubled inside quotes");
  expect(field("two\nlines") == "\"two\nlines\"" && field("cr\r") == "\"cr\r\"", "line breaks are quoted");
  expect(header({"x,y"}, {"m"}) == "time,\"x,y\",m\n", "the header quotes the names that need it");
  expect(throws<std::invalid_argument>([] { header({"time"}, {"v"}); }), "a sensor named time is refused");
  expect(throws<std::invalid_argument>([] { check_names({"a"}, {"time"}); }), "a motor named time is refused");
  expect(!throws<std::invalid_argument>([] { check_names({"Time", "utime"}, {"times"}); }),
         "only the exact name time clashes");

  // Time column: seconds, six decimals, exact.
  expect(seconds_field(0) == "0.000000", "time 0");
  expect(seconds_field(100000) == "0.100000", "100 ms");
  expect(seconds_field(1234567891) == "1234.567891", "every microsecond is kept");
  expect(seconds_field(-1500000) == "-1.500000", "a time before the first sample");
  expect(seconds_field(-1) == "-0.000001", "one microsecond before");
  expect(seconds_field(INT64_MAX) == "9223372036854.775807", "the largest time");
  expect(seconds_field(INT64_MIN) == "-9223372036854.775808", "the smallest time");
  expect(microseconds(0.1) == 100000 && microseconds(1.0000004) == 1000000 && microseconds(-2.5e-6) == -3,
         "seconds to the nearest microsecond");

  // Numbers: 17 significant digits, reading back exactly; finite only.
  for (double v : {0.1, 1.0 / 3.0, -2.5e-300, 1e300, 4.9406564584124654e-324, 123456789.125}) {
    expect(std::strtod(number(v).c_str(), nullptr) == v, "the value " + number(v) + " reads back exactly");
  }
  expect(number(0.1) == "0.10000000000000001" && number(2.0) == "2", "the %.17g form");
  expect(throws<std::invalid_argument>([&] { number(nan); }) && throws<std::invalid_argument>([&] { number(-inf); }),
         "NaN and infinity are refused");
  expect(row(250000, {1.0, 0.5}, {-0.25}) == "0.250000,1,0.5,-0.25\n", "a row: time, sensors, motors");

  // The writer: header, rows timed from the first sample, refusals that write nothing.
  const std::string path = arg + "/btr_demo_csv_test.csv";
  {
    Writer csv(path, {"s1", "s,2"}, {"m"});
    csv.add(1700000000123456, {1.0, 2.0}, {0.1});
    csv.add(1700000000223456, {1.5, 2.5}, {0.2});
    expect(throws<std::invalid_argument>([&] { csv.add(1700000000323456, {1.0}, {0.1}); }), "a short sample");
    expect(throws<std::invalid_argument>([&] { csv.add(1700000000323456, {1.0, nan}, {0.1}); }), "a NaN reading");
    expect(throws<std::invalid_argument>([&] { csv.add(1700000000323456, {1.0, 2.0}, {inf}); }), "an infinite command");
    expect(throws<std::invalid_argument>([&] { csv.add(INT64_MIN, {1.0, 2.0}, {0.1}); }),
           "a time beyond the range of the first sample's");
    csv.add(1700000000123455, {3.0, 4.0}, {0.3});
    expect(csv.samples() == 3, "three samples counted");
    csv.close();
    csv.close();  // a second close does nothing
    expect(throws<std::runtime_error>([&] { csv.add(0, {1.0, 2.0}, {0.1}); }), "no row after close");
  }
  expect(read(path) == "time,s1,\"s,2\",m\n"
                       "0.000000,1,2,0.10000000000000001\n"
                       "0.100000,1.5,2.5,0.20000000000000001\n"
                       "-0.000001,3,4,0.29999999999999999\n",
         "the file holds the header and exactly the rows accepted:\n" + read(path));
  std::remove(path.c_str());
  expect(throws<std::invalid_argument>([&] { Writer csv(path, {"time"}, {"m"}); }), "a channel named time");
  expect(std::fopen(path.c_str(), "r") == nullptr, "no file is created for a refused channel name");
  expect(throws<std::runtime_error>([&] { Writer csv(arg + "/no-such-folder/x.csv", {"s"}, {"m"}); }),
         "a file that cannot be created");

  return btr_check::finish();
}
