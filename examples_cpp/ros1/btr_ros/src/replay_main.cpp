// btr_node: replays demonstrations on a ROS 1 robot with Bayesian Trajectory
// Replay (recording is btr_record_node's).
#include "replay_node.hpp"

namespace {

const char *const usage_text =
    "usage: rosrun btr_ros btr_node [ROS remappings, e.g. __ns:=/robot]  (private parameters ~NAME)\n"
    "\n"
    "Replays the demonstrations of a demo set on the robot with Bayesian Trajectory Replay\n"
    "(recording them: btr_record_node). Private parameters (an unknown one is refused, naming\n"
    "the closest known one; a parameter of btr_record_node is refused too):\n"
    "  ~demos             demo-set JSON file (required)\n"
    "  ~rate              steps per second (default 10)\n"
    "  ~step_on_message   step on each message of the first input, at most once per 0.9/~rate s\n"
    "                     of ROS time on average, with room for jitter (default false: step on a\n"
    "                     ~rate timer)\n"
    "  ~sensor_timeout    seconds after which an input is stale: zero commands (default 0.5)\n"
    "  ~max_blind_steps   after this many periods in a row without a reading that informs the\n"
    "                     replay (a finite value of a sensor of weight > 0, in a step that\n"
    "                     succeeded), zero commands and no stepping until one returns\n"
    "                     (default 2 s worth at ~rate; 0 = off)\n"
    "  ~stop_on_finish    zero commands once the replay has finished (default true)\n"
    "  ~stop_when_lost    zero commands once the lost detector finds the replay lost, until ~reset,\n"
    "                     or ~start once it reads tracking again (default: true when the demo set\n"
    "                     has a lost_threshold, its calibration)\n"
    "  ~posterior_image_rate  pictures a second on ~posterior_image while it has a subscriber\n"
    "                     (default 2, at most 10; 0 = none)\n"
    "  ~params            the library's parameters over the demo set's own, a map NAME: VALUE\n"
    "  ~autostart         start replaying at once (default true)\n"
    "  ~twist_linear, ~twist_angular  motor channels published on cmd_vel\n"
    "  ~adapters          LaserScan sectors and IMU tilt inputs; ~sensor_channels: the sensors topic\n"
    "  ~diagnostic_period diagnostics period (s)\n"
    "  ~mode              replay, or unset (kept from when one node did both; record: btr_record_node)\n"
    "Topics: sensors (and the adapters' inputs) in; command, cmd_vel, finished, surprise,\n"
    "lost_statistic, lost, ~posterior_image out; services ~reset, ~start, ~stop.\n"
    "See examples_cpp/ros1/README.md.\n";

}  // namespace

int main(int argc, char **argv) {
  // The keys of ~params, as the library lists them.
  std::string usage = usage_text;
  usage += "Keys of ~params (SPEC §8):";
  for (const btr::Parameter &p : btr::parameters()) {
    usage += " " + p.name + (p.kind == btr::ParamKind::string ? " (word)"
                             : p.kind == btr::ParamKind::integer ? " (whole number)" : "");
  }
  usage += "\n";
  return btr_ros::run_node<btr_ros::ReplayNode>(argc, argv, "btr_node", usage.c_str());
}
