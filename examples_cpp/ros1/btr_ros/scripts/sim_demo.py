#!/usr/bin/env python3
"""Teach and repeat with the simulated e-puck (sim_demo.launch): the scripted
teleoperator drives ~demos demonstrations of ~task while btr_record
(btr_record_node) records them, then btr_node replays ~trials trials and the
traces are drawn to ~out/traces-TASK.png.

Parameters: ~task, ~demos, ~trials, ~seed, ~record_seed, ~clock (lockstep |
realtime), ~out (directory), ~btr_sim (the btr-sim executable), ~channels (the
robot's channel layout), and the bridge's ~timeout and ~settle.
"""
import glob
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import roslib.packages
import rospy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sim_bridge  # noqa: E402

KNOWN = {"task", "demos", "trials", "seed", "record_seed", "clock", "out", "btr_sim", "channels", "timeout",
         "settle"}


def main():
    rospy.init_node("btr_sim_demo", disable_signals=True)
    try:
        bridge = sim_bridge.Bridge(KNOWN)
        task = rospy.get_param("~task", "go-to-room")
        demos = int(rospy.get_param("~demos", 8))
        trials = int(rospy.get_param("~trials", 8))
        seed = int(rospy.get_param("~seed", 2))
        record_seed = int(rospy.get_param("~record_seed", 1))
        clock = rospy.get_param("~clock", "lockstep")
        out = os.path.abspath(os.path.expanduser(rospy.get_param("~out", "btr-sim-demo")))
        btr_sim = rospy.get_param("~btr_sim", "btr-sim")
        channels = rospy.get_param("~channels")
        if clock not in ("lockstep", "realtime"):
            raise ValueError("~clock must be lockstep or realtime, not %r" % clock)
        if shutil.which(btr_sim) is None:
            raise ValueError("~btr_sim: no executable %r (build it with cargo build --release -p btr-sim "
                             "and pass btr_sim:=$PWD/target/release/btr-sim)" % btr_sim)
    except (ValueError, KeyError) as e:
        rospy.logfatal("%s", e)
        return 2
    demo_dir = os.path.join(out, "demos")
    os.makedirs(demo_dir, exist_ok=True)
    for old in glob.glob(os.path.join(demo_dir, "run-*.csv")):
        os.remove(old)
    common = ["--task", task, "--record-seed", str(record_seed), "--demos", str(demos), "--clock", clock]

    rospy.loginfo("recording %d %s demonstrations with the scripted teleoperator (%s)", demos, task, clock)
    if bridge.run([btr_sim, "robot", "record"] + common + ["-o", os.path.join(out, "record.json")]) != 0:
        rospy.logfatal("the recording failed")
        return 1
    # The recording left its last time latched on /clock, and the replay's clock starts
    # again at 0: a btr_node started now would take that time for the present and hold
    # every reading of the replay as too early. It starts at time 0 instead.
    bridge.publish_clock(0.0)
    files = sorted(glob.glob(os.path.join(demo_dir, "run-*.csv")))
    skeleton = json.load(open(channels))
    skeleton["demos"] = [{"file": os.path.relpath(f, out)} for f in files]
    demo_set = os.path.join(out, "demos.json")
    with open(demo_set, "w") as f:
        json.dump(skeleton, f, indent=1)
    longest = max(sum(1 for _ in open(f)) - 1 for f in files)
    rospy.loginfo("%d demonstrations in %s; replaying %d trials", len(files), demo_set, trials)

    node = roslib.packages.find_node("btr_ros", "btr_node")
    if not node:
        rospy.logfatal("btr_node of package btr_ros not found (is the workspace's setup.bash sourced?)")
        return 1
    replayer = subprocess.Popen([node[0], "__name:=btr",
                                 "_demos:=" + demo_set, "_step_on_message:=true", "_sensor_timeout:=0.5"])
    traces = os.path.join(out, "traces-%s.png" % task)
    try:
        status = bridge.run([btr_sim, "robot", "replay"] + common +
                            ["--trials", str(trials), "--seed", str(seed), "--time-limit", str(2 * longest),
                             "-o", os.path.join(out, "summary.json"), "--traces", traces])
    finally:
        replayer.send_signal(2)
        replayer.wait()
    if status != 0:
        rospy.logfatal("the replay failed")
        return 1
    summary = json.load(open(os.path.join(out, "summary.json")))
    counts = ", ".join("%s %d" % kv for kv in summary["counts"].items() if kv[1])
    rospy.loginfo("outcomes of %d trials with %d demonstrations: %s%s", summary["trials"], summary["demos"],
                  counts, sim_bridge.in_context(task, summary["demos"]))
    rospy.loginfo("traces: %s; done", traces)
    if os.environ.get("DISPLAY") and shutil.which("xdg-open"):
        subprocess.Popen(["xdg-open", traces])
    return 0


def launched_by_roslaunch():
    """The pid of the roslaunch that started this node, or None."""
    parent = os.getppid()
    try:
        with open("/proc/%d/cmdline" % parent, "rb") as f:
            words = f.read().split(b"\0")
    except OSError:
        return None
    return parent if any(os.path.basename(w) == b"roslaunch" for w in words[:2]) else None


if __name__ == "__main__":
    status = main()
    rospy.signal_shutdown("demo done")
    launcher = launched_by_roslaunch()
    if status == 0 and launcher is not None:
        # A required node that exits ends the launch with roslaunch's "REQUIRED process has
        # died" banner, as for a crash. After a clean finish, ask roslaunch to shut the launch
        # down instead (as Ctrl-C does) and wait for it to stop this node.
        os.kill(launcher, signal.SIGINT)
        try:
            time.sleep(30)
        except KeyboardInterrupt:
            pass
    sys.exit(status)
