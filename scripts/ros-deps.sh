#!/usr/bin/env bash
# Install, from Debian's packages, everything the ROS 1 node and its test need:
# catkin, roscpp and the message packages, diagnostic_updater, rospy/rostest,
# rosbag, roscore, rosrun (rosbash) and image_view (ros-image-view: the
# picture of the posterior is viewed, and saved by its test, with it),
# nlohmann-json (the shared recorder rules' test), valgrind (the shared rules'
# tests run under it), cmake and a C++ compiler. Idempotent: packages already
# installed are left alone, and nothing is fetched when all are present.
set -euo pipefail

packages=(
  build-essential cmake pkg-config nlohmann-json3-dev
  catkin ros-core-dev ros-core
  libroscpp-dev libstd-msgs-dev libgeometry-msgs-dev libsensor-msgs-dev
  libstd-srvs-dev libdiagnostic-updater-dev librostest-dev
  ros-std-msgs ros-geometry-msgs ros-sensor-msgs ros-std-srvs ros-diagnostic-msgs
  python3-rospy python3-rostest python3-rosbag python3-roslaunch python3-rosmaster
  python3-rostopic python3-rosservice python3-rosnode python3-rosparam
  python3-std-msgs python3-geometry-msgs python3-sensor-msgs python3-std-srvs
  python3-diagnostic-msgs python3-rosunit rosout
  rosbash ros-image-view valgrind
)

# shellcheck source=lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
apt_install "${packages[@]}"
echo "ros-deps: ${#packages[@]} Debian packages present"
