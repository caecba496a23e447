#!/usr/bin/env python3
"""End-to-end tests of btr_node (replay) and btr_record_node (recording) against
a running ROS master, on rostest (test/node.test):

    rostest --reuse-master btr_ros node.test node:=... record_node:=... btr:=... golden:=... work:=...

scripts/test-ros.sh runs it with the catkin workspace's devel/setup.bash
sourced. Each test method is one unittest test; inside it, every check
prints a line "PASS: name" or "FAIL: name: why", and the test fails with
the failed checks' reasons once all of its checks have run.
"""
import argparse
import csv
import glob
import json
import math
import os
import random
import signal
import struct
import subprocess
import sys
import time
import unittest
import xmlrpc.client

import rosbag
import rosgraph
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Image, Imu, LaserScan
from std_msgs.msg import Bool, Float64, Float64MultiArray
from std_srvs.srv import Trigger

CHECKS = []  # (ok, what) of the test method running


def check(name, ok, why=""):
    CHECKS.append((bool(ok), "%s: %s" % (name, why)))
    print(("PASS: %s" % name) if ok else ("FAIL: %s: %s" % (name, why)), flush=True)
    return ok


def close(got, want):
    """SPEC section 12 tolerance."""
    return abs(got - want) <= 1e-9 + 1e-6 * abs(want)


def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]


def wait_until(predicate, timeout, period=0.01):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(period)
    return predicate()


class Collector:
    """Keeps every message of a topic with its arrival time."""

    def __init__(self, topic, msg_type):
        self.items = []
        self.sub = rospy.Subscriber(topic, msg_type, self._on, queue_size=1000)

    def _on(self, msg):
        self.items.append((time.monotonic(), msg))

    def count(self):
        return len(self.items)

    def last(self):
        return self.items[-1][1] if self.items else None

    def since(self, t):
        return [m for (at, m) in self.items if at >= t]

    def close(self):
        self.sub.unregister()


class Process:
    """A child process (btr_node, roslaunch, rosbag), ended by SIGINT, then SIGKILL.

    Children stay in this script's process group, so whoever runs the tests can
    end all of them at once."""

    live = []

    def __init__(self, argv, log_path, env=None, ros_node=None):
        self.ros_node = ros_node  # for roslaunch: the node it starts, in a process group of its own
        self.log_path = log_path
        self.log = open(log_path, "w")
        self.proc = subprocess.Popen(argv, stdout=self.log, stderr=subprocess.STDOUT, env=env)
        Process.live.append(self)

    def wait(self, timeout):
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def node_pid(self):
        """The pid of self.ros_node, asked from the node itself; None if it is not up."""
        try:
            uri = rosgraph.Master("/btr_node_test").lookupNode(self.ros_node)
            code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/btr_node_test")
            return pid if code == 1 else None
        except Exception:
            return None

    def stop(self, timeout=10.0):
        """SIGINT (roslaunch passes it on to its nodes), then SIGKILL; returns the exit status."""
        node_pid = self.node_pid() if self.ros_node and self.proc.poll() is None else None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            if self.wait(timeout) is None:
                self.proc.kill()
                self.proc.wait()
        if node_pid is not None:  # roslaunch ended; its node must not outlive it
            try:
                os.kill(node_pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.log.close()
        if self in Process.live:
            Process.live.remove(self)
        return self.proc.returncode

    def output(self):
        self.log.flush()
        with open(self.log_path) as f:
            return f.read()


def stop_all():
    for p in list(Process.live):
        p.stop(timeout=5.0)


class Env:
    def __init__(self, args):
        self.node = args.node
        self.record_node = args.record_node
        self.btr = args.btr
        self.golden = args.golden
        self.work = args.work
        self.share = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the package's folder
        os.makedirs(self.work, exist_ok=True)

    def path(self, name):
        return os.path.join(self.work, name)

    def case(self, name):
        with open(os.path.join(self.golden, name)) as f:
            return json.load(f)

    def case_path(self, name):
        return os.path.join(self.golden, name)

    def run_node(self, ns, name, params, tag, record=False):
        """btr_node (btr_record_node with record) started directly, its private parameters set first."""
        for key in rospy.get_param_names():
            if key.startswith("/%s/%s/" % (ns, name)):
                rospy.delete_param(key)
        for key, value in params.items():
            rospy.set_param("/%s/%s/%s" % (ns, name, key), value)
        executable = self.record_node if record else self.node
        return Process([executable, "__ns:=/" + ns, "__name:=" + name], self.path(tag + ".log"))

    def launch(self, ns, launch_file, largs, tag, name="btr"):
        for key in rospy.get_param_names():  # nothing left from an earlier run on this master
            if key.startswith("/%s/%s/" % (ns, name)):
                rospy.delete_param(key)
        env = dict(os.environ, ROS_NAMESPACE="/" + ns)
        argv = ["roslaunch", "btr_ros", launch_file] + ["%s:=%s" % kv for kv in largs.items()]
        return Process(argv, self.path(tag + ".log"), env=env, ros_node="/%s/%s" % (ns, name))


def write_yaml(path, params):
    # JSON is YAML: rosparam loads it as is.
    with open(path, "w") as f:
        json.dump(params, f, indent=1)
    return path


def connected(pub_or_sub, timeout=15.0):
    return wait_until(lambda: pub_or_sub.get_num_connections() > 0, timeout)


def array(values):
    return Float64MultiArray(data=[float("nan") if v is None else float(v) for v in values])


def service(ns, name, srv, timeout=15.0):
    full = "/%s/%s/%s" % (ns, name, srv)
    rospy.wait_for_service(full, timeout)
    return rospy.ServiceProxy(full, Trigger)


# --------------------------------------------------------------------------
# Replay of a golden case, one observation per message (replay.launch).
def test_replay_golden(env, case_name):
    case = env.case(case_name)
    motors = [c["name"] for c in case["channels"] if c["kind"] == "motor"]
    ns = "replay_" + case_name.replace(".json", "").replace("-", "_")
    config = write_yaml(env.path(ns + ".yaml"), {
        "step_on_message": True, "stop_on_finish": False, "sensor_timeout": 5.0, "rate": 10.0,
        "twist_linear": motors[0], "twist_angular": motors[1] if len(motors) > 1 else ""})
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    twists = Collector("/%s/cmd_vel" % ns, Twist)
    finished = Collector("/%s/finished" % ns, Bool)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.launch(ns, "replay.launch", {"demos": env.case_path(case_name), "config": config}, ns)
    try:
        service(ns, "btr", "reset")
        if not check("%s: node up and connected" % case_name,
                     connected(pub) and connected(commands.sub) and connected(twists.sub),
                     "no connection; log:\n" + node.output()):
            return
        time.sleep(0.3)
        base, base_twist = commands.count(), twists.count()
        bad, finished_seen, twist_bad, timeouts = [], [], [], 0
        for i, (obs, want) in enumerate(zip(case["observations"], case["expected"])):
            pub.publish(array(obs))
            if not wait_until(lambda: commands.count() > base + i and twists.count() > base_twist + i, 5.0):
                timeouts += 1
                break
            got = list(commands.items[base + i][1].data)
            if len(got) != len(want["command"]) or not all(close(g, w) for g, w in zip(got, want["command"])):
                bad.append("step %d: got %s, want %s" % (i, got, want["command"]))
            tw = twists.items[base_twist + i][1]
            if not (tw.linear.x == got[0] and tw.angular.z == (got[1] if len(got) > 1 else 0.0)):
                twist_bad.append("step %d: cmd_vel (%g, %g) for command %s" % (i, tw.linear.x, tw.angular.z, got))
            wait_until(lambda: finished.last() is not None and finished.last().data == want["finished"], 2.0)
            finished_seen.append(finished.last().data if finished.last() is not None else None)
        n = len(case["expected"])
        check("%s: %d commands within tolerance" % (case_name, n), not bad and not timeouts,
              "; ".join(bad[:3]) or "no command after an observation")
        check("%s: cmd_vel carries the mapped motor channels" % case_name, not twist_bad and not timeouts,
              "; ".join(twist_bad[:3]))
        want_finished = [e["finished"] for e in case["expected"]]
        first = want_finished.index(True) if True in want_finished else None
        check("%s: finished true from step %s as expected" % (case_name, first), finished_seen == want_finished,
              "finished per step %s, want %s" % (finished_seen, want_finished))
        time.sleep(0.2)
        check("%s: one command per observation" % case_name, commands.count() - base == n,
              "%d commands for %d observations" % (commands.count() - base, n))

        def replay_status():
            for msg in diagnostics.since(0):
                for st in msg.status:
                    if "replay" in st.name and any(kv.key == "end probability" for kv in st.values):
                        steps = [kv.value for kv in st.values if kv.key == "steps"]
                        if steps and int(steps[0]) == n:
                            return st
            return None
        check("%s: diagnostics report the replay" % case_name, wait_until(lambda: replay_status() is not None, 3.0),
              "no replay status with %d steps on /diagnostics" % n)
    finally:
        node.stop()
        for c in (commands, twists, finished, diagnostics):
            c.close()
        pub.unregister()


# --------------------------------------------------------------------------
# stop_on_finish (default) gives zero commands once finished; ~reset restarts.
def test_stop_on_finish_and_reset(env):
    case_name = "original-test.json"
    case = env.case(case_name)
    ns = "finish"
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    finished = Collector("/%s/finished" % ns, Bool)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    # ~mode replay: accepted by the replay node (kept from when one node did both).
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "step_on_message": True,
                                    "sensor_timeout": 5.0, "mode": "replay"}, ns)
    try:
        reset = service(ns, "btr", "reset")
        connected(pub)
        connected(commands.sub)
        time.sleep(0.3)
        want_finished = [e["finished"] for e in case["expected"]]
        first = want_finished.index(True)

        def run_once():
            base = commands.count()
            out = []
            for i, obs in enumerate(case["observations"]):
                pub.publish(array(obs))
                if not wait_until(lambda: commands.count() > base + i, 5.0):
                    return out
                out.append(list(commands.items[base + i][1].data))
            return out

        got = run_once()
        want = [e["command"] if i < first else [0.0] * len(e["command"]) for i, e in enumerate(case["expected"])]
        ok = len(got) == len(want) and all(len(g) == len(w) and all(close(a, b) for a, b in zip(g, w))
                                           for g, w in zip(got, want))
        check("stop_on_finish: replay commands until step %d, zeros from then on" % first, ok,
              "got %s, want %s" % (got, want))
        check("stop_on_finish: finished latched true", wait_until(lambda: finished.last().data is True, 2.0),
              "finished is %s" % finished.last())
        res = reset()
        check("~reset succeeds", res.success and wait_until(lambda: finished.last().data is False, 2.0),
              "reset returned %s, finished %s" % (res, finished.last()))
        again = run_once()
        check("~reset restarts the replay from the beginning", again == got, "after reset %s, before %s" % (again, got))
    finally:
        node.stop()
        commands.close()
        finished.close()
        pub.unregister()


# --------------------------------------------------------------------------
# Stale sensors: zero cmd_vel within 2 x sensor_timeout; recovery; zero on shutdown.
def test_stale(env, step_on_message):
    case_name = "case-7.json"
    case = env.case(case_name)
    timeout = 0.5
    mode = "step_on_message" if step_on_message else "timer"
    ns = "stale_" + mode
    twists = Collector("/%s/cmd_vel" % ns, Twist)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "step_on_message": step_on_message,
                                    "sensor_timeout": timeout, "rate": 10.0, "stop_on_finish": False,
                                    "twist_linear": "m0", "twist_angular": "m1"}, ns)
    obs = case["demos"][0]["sensors"][0]

    def moving(msg):
        return msg is not None and (msg.linear.x != 0.0 or msg.angular.z != 0.0)

    def feed(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(array(obs))
            time.sleep(0.05)
        return time.monotonic()

    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(twists.sub)
        time.sleep(0.3)
        stopped_at = feed(1.5)
        was_moving = moving(twists.last())
        ok = wait_until(lambda: any(not moving(m) for m in twists.since(stopped_at)), 3 * timeout)
        zeros = [at for (at, m) in twists.items if at >= stopped_at and not moving(m)]
        delay = (zeros[0] - stopped_at) if zeros else float("inf")
        check("stale sensors (%s): zero cmd_vel %.2f s after the last message (limit %.1f s)"
              % (mode, delay, 2 * timeout), was_moving and ok and delay <= 2 * timeout,
              "moving before: %s, first zero after %.2f s" % (was_moving, delay))
        feed(0.5)
        check("stale sensors (%s): commands resume with fresh sensors" % mode, moving(twists.last()),
              "last cmd_vel %s" % twists.last())
        feed(0.2)
        count = twists.count()
        status = node.stop()
        got_zero = wait_until(lambda: twists.count() > count and not moving(twists.last()), 2.0)
        check("shutdown (%s): zero cmd_vel on SIGINT, exit status 0" % mode, got_zero and status == 0,
              "zero received: %s, status %s" % (got_zero, status))
    finally:
        node.stop()
        twists.close()
        pub.unregister()


# --------------------------------------------------------------------------
# A library error (an infinite reading, SPEC section 6) gives a zero command and a log line.
def test_library_error(env):
    case_name = "case-7.json"
    case = env.case(case_name)
    ns = "lib_error"
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "step_on_message": True,
                                    "sensor_timeout": 5.0, "stop_on_finish": False}, ns)
    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(commands.sub)
        time.sleep(0.3)
        obs = case["demos"][0]["sensors"][0]
        bad = list(obs)
        bad[0] = float("inf")
        base = commands.count()
        pub.publish(array(bad))
        wait_until(lambda: commands.count() > base, 5.0)
        got_zero = commands.count() > base and all(v == 0.0 for v in commands.items[base][1].data)
        pub.publish(array(obs))
        wait_until(lambda: commands.count() > base + 1, 5.0)
        recovered = commands.count() > base + 1 and any(v != 0.0 for v in commands.items[base + 1][1].data)
        time.sleep(0.2)
        logged = "replay step failed" in node.output()
        check("library error: zero command, error logged, next step replays", got_zero and logged and recovered,
              "zero: %s, logged: %s, recovered: %s" % (got_zero, logged, recovered))

        # ~stop pauses (zero commands), ~start resumes.
        stop, start = service(ns, "btr", "stop"), service(ns, "btr", "start")
        paused = stop().success
        base = commands.count()
        for _ in range(3):
            pub.publish(array(obs))
            time.sleep(0.05)
        wait_until(lambda: commands.count() >= base + 3, 5.0)
        zeros_while_paused = commands.count() >= base + 3 and \
            all(all(v == 0.0 for v in m.data) for _, m in commands.items[base:])
        resumed = start().success
        base = commands.count()
        # A zero command of the paused period may still come after the resume (a busy
        # machine): the replay's command must come among the answers that follow.
        nonzero_since = lambda: any(any(v != 0.0 for v in m.data) for _, m in commands.items[base:])
        for _ in range(3):
            pub.publish(array(obs))
            if wait_until(nonzero_since, 1.5):
                break
        moving_again = nonzero_since()
        check("~stop pauses with zero commands, ~start resumes", paused and zeros_while_paused and resumed
              and moving_again, "paused %s, zeros %s, resumed %s, moving %s"
              % (paused, zeros_while_paused, resumed, moving_again))
    finally:
        node.stop()
        commands.close()
        pub.unregister()


# --------------------------------------------------------------------------
# Record mode fed live (record.launch): ~start / ~stop, CSV header, rows, btr check.
def btr_check(env, channels_from, csv_paths, tag):
    with open(channels_from) as f:
        base = json.load(f)
    demo_set = {"channels": base["channels"], "params": base.get("params", {}),
                "demos": [{"file": os.path.basename(p)} for p in csv_paths]}
    path = os.path.join(os.path.dirname(csv_paths[0]), tag + "-demos.json")
    with open(path, "w") as f:
        json.dump(demo_set, f, indent=1)
    run = subprocess.run([env.btr, "check", path], capture_output=True, text=True, timeout=60)
    return run.returncode, run.stdout + run.stderr


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def test_record_live(env):
    case_name = "case-7.json"
    case = env.case(case_name)
    ns = "record_live"
    out_dir = env.path("record_live")
    os.makedirs(out_dir, exist_ok=True)
    for f in os.listdir(out_dir):
        os.remove(os.path.join(out_dir, f))
    config = write_yaml(env.path(ns + ".yaml"), {"rate": 10.0, "sensor_timeout": 0.5})
    sensors = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    teleop = rospy.Publisher("/%s/teleop" % ns, Float64MultiArray, queue_size=100)
    node = env.launch(ns, "record.launch", {"channels": env.case_path(case_name), "config": config,
                                            "record_path": os.path.join(out_dir, "run-{n}.csv"),
                                            "node_name": "btr"}, ns)
    demo = case["demos"][0]
    try:
        start = service(ns, "btr", "start")
        stop = service(ns, "btr", "stop")
        connected(sensors)
        connected(teleop)

        def feed(seconds, driven=True):
            end = time.monotonic() + seconds
            i = 0
            while time.monotonic() < end:
                k = i % len(demo["sensors"])
                if driven:
                    teleop.publish(array(demo["motors"][k]))
                sensors.publish(array(demo["sensors"][k]))
                i += 1
                time.sleep(0.05)
            return time.monotonic()

        feed(0.5)  # inputs fresh before the recording starts
        res = start()
        t0 = time.monotonic()
        t1 = feed(3.0)
        feed(1.0, driven=False)
        res2 = stop()
        duration = time.monotonic() - t0
        first = os.path.join(out_dir, "run-01.csv")
        check("record: ~start / ~stop succeed", res.success and res2.success and first in res.message,
              "start %s, stop %s" % (res, res2))
        header, rows = read_csv(first)
        names = ["time"] + [c["name"] for c in case["channels"] if c["kind"] == "sensor"] + \
                [c["name"] for c in case["channels"] if c["kind"] == "motor"]
        check("record: CSV header names the channels", header == names, "header %s, want %s" % (header, names))
        expected_rows = duration * 10.0
        check("record: %d rows for %.2f s at 10 Hz" % (len(rows), duration), abs(len(rows) - expected_rows) <= 2.5,
              "%d rows, expected about %.1f" % (len(rows), expected_rows))
        n_s = len(demo["sensors"][0])
        zero = [0.0] * len(demo["motors"][0])
        idle = [i for i, r in enumerate(rows) if list(map(float, r[1 + n_s:])) == zero]
        driven_rows = rows[:idle[0]] if idle else rows
        width_ok = all(len(r) == len(names) for r in rows)
        values_ok = all(list(map(float, r[1:1 + n_s])) in demo["sensors"] for r in rows) and \
            all(list(map(float, r[1 + n_s:])) in demo["motors"] for r in driven_rows)
        check("record: rows hold the published samples", width_ok and values_ok and rows, "rows %s" % rows[:3])
        # Teleoperation silent for 1 s: zero commands once it is older than the 0.5 s timeout.
        idle_expected = (time.monotonic() - t1 - 0.5) * 10.0
        check("record: %d samples without teleoperation hold zero commands" % len(idle),
              idle and idle == list(range(idle[0], len(rows))) and abs(len(idle) - idle_expected) <= 2.5,
              "zero-command rows %s of %d, expected about %.1f at the end" % (idle, len(rows), idle_expected))
        code, text = btr_check(env, env.case_path(case_name), [first], ns)
        check("record: btr check accepts a demo set listing the CSV",
              code == 0 and ("1 (%d samples" % len(rows)) in text, text)
        res3 = start()
        feed(0.5)
        res4 = stop()
        check("record: a second ~start writes the next numbered file",
              res3.success and res4.success and os.path.join(out_dir, "run-02.csv") in res3.message,
              "start %s" % res3)
    finally:
        node.stop()
        sensors.unregister()
        teleop.unregister()


# --------------------------------------------------------------------------
# Record mode fed by rosbag play: LaserScan sectors, Imu roll/pitch, cmd_vel Twist.
def quaternion(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def sector_mean(scan, lo, hi, clip):
    """The mean range of an arc, written from the LaserScan definition."""
    total, n = 0.0, 0
    amin, inc = f32(scan.angle_min), f32(scan.angle_increment)
    for i, r in enumerate(scan.ranges):
        a = amin + i * inc
        if not (lo <= a <= hi):
            continue
        r = f32(r)
        if math.isnan(r):
            continue
        if math.isinf(r):
            r = clip if r > 0 else f32(scan.range_min)
        elif r < f32(scan.range_min) or r > f32(scan.range_max):
            continue
        total += min(r, clip)
        n += 1
    return total / n


def test_record_rosbag(env):
    ns = "record_bag"
    out_dir = env.path("record_bag")
    os.makedirs(out_dir, exist_ok=True)
    for f in os.listdir(out_dir):
        os.remove(os.path.join(out_dir, f))
    clip = 3.0
    sectors = [("right", -1.5, -0.5), ("front", -0.25, 0.25), ("left", 0.5, 1.5)]
    channels = [{"name": n, "kind": "sensor", "min": 0.0, "max": clip, "sigma": 0.1} for n, _, _ in sectors]
    channels += [{"name": n, "kind": "sensor", "min": -0.5, "max": 0.5, "sigma": 0.09} for n in ("roll", "pitch")]
    channels += [{"name": "v", "kind": "motor", "min": -0.5, "max": 0.5},
                 {"name": "w", "kind": "motor", "min": -1.0, "max": 1.0}]
    channels_path = os.path.join(out_dir, "channels.json")
    with open(channels_path, "w") as f:
        json.dump({"channels": channels, "demos": []}, f)

    samples = 30
    bag_path = os.path.join(out_dir, "teleop.bag")
    expected = []
    t0 = rospy.Time.from_sec(1000.0)
    with rosbag.Bag(bag_path, "w") as bag:
        for i in range(samples):
            t = t0 + rospy.Duration.from_sec(0.1 * i)
            twist = Twist()
            twist.linear.x = 0.3 * math.sin(0.2 * i)
            twist.angular.z = -0.4 + 0.02 * i
            bag.write("/%s/cmd_vel" % ns, twist, t - rospy.Duration.from_sec(0.03))
            roll, pitch = 0.01 * i - 0.1, 0.2 * math.cos(0.3 * i)
            imu = Imu()
            imu.header.stamp = t
            (imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w) = \
                quaternion(roll, pitch, 0.05 * i)
            bag.write("/%s/imu" % ns, imu, t - rospy.Duration.from_sec(0.015))
            scan = LaserScan()
            scan.header.stamp = t
            scan.angle_min, scan.angle_max = -math.pi / 2, math.pi / 2
            scan.angle_increment = math.pi / 180
            scan.range_min, scan.range_max = 0.05, 10.0
            scan.ranges = [float("inf") if (k + i) % 17 == 0 else float("nan") if (k * i) % 23 == 5
                           else 0.2 + ((k * 7 + i * 3) % 50) / 10.0 for k in range(181)]
            bag.write("/%s/scan" % ns, scan, t)
            expected.append([sector_mean(scan, lo, hi, clip) for _, lo, hi in sectors] +
                            [roll, pitch, twist.linear.x, twist.angular.z])

    record_path = os.path.join(out_dir, "bag-run.csv")
    # ~mode record: accepted by the record node (kept from when one node did both).
    node = env.run_node(ns, "btr", {
        "mode": "record", "demos": channels_path, "record_path": record_path, "autostart": True,
        "step_on_message": True, "sensor_timeout": 0.5, "teleop_input": "cmd_vel",
        "twist_linear": "v", "twist_angular": "w",
        "adapters": [{"type": "laser_sectors", "topic": "scan", "max_range": clip,
                      "sectors": [{"channel": n, "from": lo, "to": hi} for n, lo, hi in sectors]},
                     {"type": "imu_tilt", "topic": "imu", "roll": "roll", "pitch": "pitch"}]}, ns, record=True)
    try:
        stop = service(ns, "btr", "stop")
        play = Process(["rosbag", "play", "--wait-for-subscribers", "-q", bag_path], env.path(ns + "-play.log"))
        status = play.wait(60)
        time.sleep(0.3)
        res = stop()
        check("rosbag: rosbag play into record mode, ~stop", status == 0 and res.success,
              "play status %s, stop %s; play log: %s" % (status, res, play.output()))
        header, rows = read_csv(record_path)
        names = ["time", "right", "front", "left", "roll", "pitch", "v", "w"]
        check("rosbag: CSV header", header == names, "header %s" % header)
        check("rosbag: one row per scan (%d)" % samples, len(rows) == samples, "%d rows" % len(rows))
        bad = []
        for i, (row, want) in enumerate(zip(rows, expected)):
            got = list(map(float, row[1:]))
            if not all(abs(g - w) <= 1e-9 for g, w in zip(got, want)):
                bad.append("row %d: %s, want %s" % (i, got, want))
        check("rosbag: laser sectors, IMU roll/pitch and cmd_vel recorded", not bad and rows, "; ".join(bad[:2]))
        code, text = btr_check(env, channels_path, [record_path], ns)
        check("rosbag: btr check accepts the recording", code == 0 and ("1 (%d samples" % len(rows)) in text, text)
    finally:
        node.stop()


# --------------------------------------------------------------------------
# The shipped launch file and configuration: record.launch with its defaults.
def test_example_config(env):
    ns = "example"
    out = env.path("example-{n}.csv")
    node = env.launch(ns, "record.launch", {"record_path": out}, ns, name="btr_record")
    try:
        service(ns, "btr_record", "start")
        me = "/%s/btr_record" % ns
        _, subscribers, _ = rosgraph.Master("/btr_node_test").getSystemState()
        topics = sorted(t for t, nodes in subscribers if me in nodes)
        want = sorted("/%s/%s" % (ns, t) for t in ("scan", "imu/data", "cmd_vel"))
        check("example config: record.launch subscribes the lidar, IMU and cmd_vel", topics == want,
              "subscribed %s, want %s; log:\n%s" % (topics, want, node.output()))
        sectors = rospy.get_param(me + "/adapters")[0]["sectors"]
        check("example config: sector angles in deg() are loaded as radians",
              abs(sectors[0]["from"] + math.pi / 2) < 1e-12 and abs(sectors[4]["to"] - math.pi / 2) < 1e-12,
              "sectors %s" % sectors)
        check("example config: no warning at start", "WARN" not in node.output(), node.output())
    finally:
        node.stop()

    # replay.launch with the same configuration: btr_node takes every key of it.
    with open(os.path.join(env.share, "config", "example_channels.json")) as f:
        channels = json.load(f)
    sensors = [c for c in channels["channels"] if c["kind"] == "sensor"]
    motors = [c for c in channels["channels"] if c["kind"] == "motor"]
    channels["demos"] = [{"sensors": [[c["min"] + (c["max"] - c["min"]) * t / 3.0 for c in sensors] for t in range(3)],
                          "motors": [[0.1 * t for _ in motors] for t in range(3)]}]
    demos = env.path("example-demos.json")
    with open(demos, "w") as f:
        json.dump(channels, f)
    ns = "example_replay"
    node = env.launch(ns, "replay.launch", {"demos": demos}, ns, name="btr")
    try:
        service(ns, "btr", "reset")
        me = "/%s/btr" % ns
        publishers, subscribers, _ = rosgraph.Master("/btr_node_test").getSystemState()
        topics = sorted(t for t, nodes in subscribers if me in nodes)
        want = sorted("/%s/%s" % (ns, t) for t in ("scan", "imu/data"))
        published = sorted(t for t, nodes in publishers if me in nodes)
        check("example config: replay.launch subscribes the lidar and IMU, publishes cmd_vel",
              topics == want and "/%s/cmd_vel" % ns in published and rospy.get_param(me + "/stop_on_finish") is True,
              "subscribed %s, want %s; published %s; log:\n%s" % (topics, want, published, node.output()))
    finally:
        node.stop()


# --------------------------------------------------------------------------
# Hostile sensor messages: scans of unusable geometry or 10^7 beams, IMU
# quaternions that are no rotation, a sensors array of absurd width. The node
# keeps running; each is counted in the diagnostics, and a bad scan is a
# missing reading for its sectors (not the whole scan's mean).
def replay_diagnostics(diagnostics, ns):
    """The latest replay status of the node in namespace ns, as a dict, or None."""
    for _, msg in reversed(diagnostics.items):
        for st in msg.status:
            if ns in st.name and "replay" in st.name and any(kv.key == "steps" for kv in st.values):
                return {kv.key: kv.value for kv in st.values}
    return None


def diag_after(diagnostics, ns, t, timeout=3.0):
    """The first replay status of ns published after monotonic time t."""
    found = []

    def newer():
        for at, msg in diagnostics.items:
            if at <= t:
                continue
            for st in msg.status:
                if ns in st.name and "replay" in st.name and any(kv.key == "steps" for kv in st.values):
                    found.append({kv.key: kv.value for kv in st.values})
                    return True
        return False
    wait_until(newer, timeout)
    return found[0] if found else None


def scan(angle_min=-1.0, angle_increment=0.1, range_min=0.05, range_max=10.0, beams=21, value=1.0):
    return LaserScan(angle_min=angle_min, angle_max=angle_min + angle_increment * (beams - 1),
                     angle_increment=angle_increment, range_min=range_min, range_max=range_max,
                     ranges=[value] * beams)


def imu(x, y, z, w):
    msg = Imu()
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = x, y, z, w
    return msg


def test_hostile_inputs(env):
    case_name = "case-7.json"
    case = env.case(case_name)
    ns = "hostile"
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    scan_pub = rospy.Publisher("/%s/scan" % ns, LaserScan, queue_size=10)
    imu_pub = rospy.Publisher("/%s/imu" % ns, Imu, queue_size=10)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=10)
    adapters = [{"type": "laser_sectors", "topic": "scan", "max_range": 3.0,
                 "sectors": [{"channel": "s0", "from": -0.5, "to": 0.5}]},
                {"type": "imu_tilt", "topic": "imu", "roll": "s1", "pitch": "s2"}]
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "rate": 10.0, "sensor_timeout": 30.0,
                                    "stop_on_finish": False, "adapters": adapters, "diagnostic_period": 0.1,
                                    "max_blind_steps": 0}, ns)
    obs = case["demos"][0]["sensors"][0]
    try:
        service(ns, "btr", "reset")
        if not check("hostile inputs: node up", connected(pub) and connected(scan_pub) and connected(imu_pub) and
                     connected(commands.sub), node.output()):
            return
        scan_pub.publish(scan())
        imu_pub.publish(imu(0.0, 0.0, 0.0, 1.0))
        pub.publish(array([obs[3]]))
        time.sleep(0.5)
        base = diag_after(diagnostics, ns, time.monotonic())
        check("hostile inputs: diagnostics list the fault counters",
              base is not None and all(k in base for k in ("invalid laser scans", "invalid IMU orientations",
                                                           "sensors messages of the wrong width")), base)
        bad_scans = [("NaN angle_min", scan(angle_min=float("nan"))),
                     ("infinite angle_increment", scan(angle_increment=float("inf"))),
                     ("NaN angle_increment", scan(angle_increment=float("nan"))),
                     ("NaN range_min", scan(range_min=float("nan"))),
                     ("NaN range_max", scan(range_max=float("nan"))),
                     ("zero angle_increment", scan(angle_increment=0.0)),
                     # Infinite or negative range limits: with -inf beams (too close), a
                     # range_min of -inf would make a reading of -inf and fail every step.
                     ("-inf range_min and -inf beams", scan(range_min=float("-inf"), value=float("-inf"))),
                     ("+inf range_min", scan(range_min=float("inf"), range_max=float("inf"))),
                     ("+inf range_max", scan(range_max=float("inf"))),
                     ("negative range_min and negative beams", scan(range_min=-5.0, value=-1.0)),
                     ("range_max below range_min", scan(range_min=2.0, range_max=1.0))]
        huge_pub, huge = scan_pub, scan(angle_increment=1e-7, beams=10 ** 7)
        for k, (what, msg) in enumerate(bad_scans):
            t = time.monotonic()
            scan_pub.publish(msg)
            time.sleep(0.3)
            scan_pub.publish(scan())  # a good scan between the bad ones
            d = diag_after(diagnostics, ns, t + 0.25)
            check("hostile inputs: scan with %s counted as invalid" % what,
                  d is not None and int(d["invalid laser scans"]) == k + 1 and node.proc.poll() is None,
                  "diagnostics %s" % d)
        check("hostile inputs: no scan made a step fail", "replay step failed" not in node.output(),
              node.output())
        huge_pub.publish(huge)
        got = wait_until(lambda: (replay_diagnostics(diagnostics, ns) or {}).get("invalid laser scans") ==
                         str(len(bad_scans) + 1), 30.0)
        check("hostile inputs: scan of %d beams counted as invalid, node alive" % len(huge.ranges),
              got and node.proc.poll() is None, "diagnostics %s" % replay_diagnostics(diagnostics, ns))

        # A bad scan is a missing reading for its sector at every step until the next scan.
        scan_pub.publish(scan(angle_min=float("nan")))
        time.sleep(0.3)
        t0 = time.monotonic()
        d0 = diag_after(diagnostics, ns, t0)
        time.sleep(0.6)
        d1 = diag_after(diagnostics, ns, time.monotonic())
        scan_pub.publish(scan())
        time.sleep(0.3)
        d2 = diag_after(diagnostics, ns, time.monotonic())
        time.sleep(0.6)
        d3 = diag_after(diagnostics, ns, time.monotonic())
        ok = None not in (d0, d1, d2, d3)
        grew = ok and int(d1["missing readings"]) - int(d0["missing readings"]) >= 3
        still = ok and int(d3["missing readings"]) == int(d2["missing readings"])
        check("hostile inputs: a bad scan makes its sector a missing reading, a good scan ends it", grew and still,
              "missing readings %s" % [d and d["missing readings"] for d in (d0, d1, d2, d3)])

        for q in ((0.0, 0.0, 0.0, 0.0), (float("nan"), 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, float("inf")),
                  (0.0, 0.0, 0.0, 1e-9), (0.0, 0.0, 0.0, 5.0), (0.0, 0.0, 0.0, 1.3), (0.1, 0.0, 0.0, 0.99)):
            imu_pub.publish(imu(*q))
            time.sleep(0.05)
        got = wait_until(lambda: (replay_diagnostics(diagnostics, ns) or {}).get("invalid IMU orientations") == "5",
                         3.0)
        time.sleep(0.3)
        got = got and replay_diagnostics(diagnostics, ns).get("invalid IMU orientations") == "5"
        check("hostile inputs: 5 quaternions that are no rotation counted, 2 near-unit ones normalised",
              got, "diagnostics %s" % replay_diagnostics(diagnostics, ns))

        pub.publish(Float64MultiArray(data=[0.5] * 10 ** 6))
        got = wait_until(lambda: (replay_diagnostics(diagnostics, ns) or {}).get(
            "sensors messages of the wrong width") == "1", 10.0)
        count = commands.count()
        time.sleep(0.5)
        check("hostile inputs: a sensors array of 10^6 values is counted and ignored; commands go on",
              got and commands.count() > count and node.proc.poll() is None,
              "diagnostics %s" % replay_diagnostics(diagnostics, ns))
        status = node.stop()
        check("hostile inputs: exit status 0", status == 0, "status %s" % status)
    finally:
        node.stop()
        commands.close()
        diagnostics.close()
        for p in (scan_pub, imu_pub, pub):
            p.unregister()


# --------------------------------------------------------------------------
# A driver publishing only NaN: after ~max_blind_steps, zero commands and no
# stepping, until a reading returns.
def test_blind_steps(env):
    case_name = "case-7.json"
    case = env.case(case_name)
    ns = "blind"
    twists = Collector("/%s/cmd_vel" % ns, Twist)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "rate": 10.0, "sensor_timeout": 0.5,
                                    "stop_on_finish": False, "twist_linear": "m0", "twist_angular": "m1",
                                    "max_blind_steps": 5, "diagnostic_period": 0.1}, ns)
    obs = case["demos"][0]["sensors"][0]

    def moving(msg):
        return msg is not None and (msg.linear.x != 0.0 or msg.angular.z != 0.0)

    def feed(values, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(array(values))
            time.sleep(0.05)
        return time.monotonic()

    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(twists.sub)
        time.sleep(0.3)
        feed(obs, 1.0)
        was_moving = moving(twists.last())
        t = time.monotonic()
        feed([None] * len(obs), 2.0)
        late = twists.since(t + 1.0)  # 5 blind steps take 0.5 s
        d0 = diag_after(diagnostics, ns, time.monotonic())
        time.sleep(0.5)
        feed([None] * len(obs), 0.5)
        d1 = diag_after(diagnostics, ns, time.monotonic())
        check("blind steps: zero cmd_vel once every reading has been missing for ~max_blind_steps",
              was_moving and late and not any(moving(m) for m in late),
              "moving before: %s, moving after 1 s blind: %s" % (was_moving, [moving(m) for m in late][:5]))
        check("blind steps: the replay is not stepped while blind, refusals counted",
              d0 and d1 and d0["steps"] == d1["steps"] and int(d1["blind steps refused"]) > 0,
              "before %s, after %s" % (d0, d1))
        feed(obs, 0.5)
        check("blind steps: commands resume when a reading returns", moving(twists.last()),
              "last cmd_vel %s" % twists.last())
    finally:
        node.stop()
        twists.close()
        diagnostics.close()
        pub.unregister()


# --------------------------------------------------------------------------
# ~step_on_message: a burst steps at most once per 0.9 / ~rate s; the latest
# message is stepped once the period has passed.
def test_step_rate_limit(env):
    case_name = "case-7.json"
    case = env.case(case_name)
    ns = "burst"
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=10000)
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "rate": 10.0, "sensor_timeout": 5.0,
                                    "step_on_message": True, "stop_on_finish": False,
                                    "diagnostic_period": 0.1}, ns)
    obs = case["demos"][0]["sensors"][0]
    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(commands.sub)
        time.sleep(0.3)
        d0 = diag_after(diagnostics, ns, time.monotonic())
        start = time.monotonic()
        sent = 0
        while time.monotonic() - start < 1.0:
            pub.publish(array(obs))
            sent += 1
        took = time.monotonic() - start
        time.sleep(0.5)
        d1 = diag_after(diagnostics, ns, time.monotonic())
        steps = int(d1["steps"]) - int(d0["steps"]) if d0 and d1 else -1
        allowed = (took + 0.5) / 0.09 + 2
        check("step rate: %d messages in %.2f s gave %d steps (at most %.0f)" % (sent, took, steps, allowed),
              0 < steps <= allowed and int(d1["messages coalesced by the step rate limit"]) > 0,
              "before %s, after %s" % (d0, d1))
    finally:
        node.stop()
        commands.close()
        diagnostics.close()
        pub.unregister()


# --------------------------------------------------------------------------
# Only a reading that weighs on the update ends a blind run: random
# interleavings of all-missing, weight-0-only (case-5 has two sensors of weight
# 0), failing (+inf) and informative readings, one step per message. Once
# ~max_blind_steps periods in a row informed nothing, a reading that cannot
# inform gets a zero command (and is not stepped); a failing one always does.
def test_blind_interleavings(env, seed, limit):
    import random
    case_name = "case-5.json"
    case = env.case(case_name)
    sensors = [c for c in case["channels"] if c["kind"] == "sensor"]
    weights = [c.get("weight", 1.0) for c in sensors]
    ns = "blind_mix_%d" % limit
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "rate": 10.0, "sensor_timeout": 5.0,
                                    "step_on_message": True, "stop_on_finish": False, "max_blind_steps": limit,
                                    "diagnostic_period": 0.1}, ns)
    rng = random.Random(seed)

    def reading(k):
        c = sensors[k]
        return c["min"] + rng.random() * (c["max"] - c["min"])

    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(commands.sub)
        time.sleep(0.3)
        uninformed, bad, kinds = 0, [], {}
        for period in range(70):
            kind = rng.choice(["all missing", "weight-0 only", "weight-0 only", "informative", "infinite"])
            kinds[kind] = kinds.get(kind, 0) + 1
            values = [None] * len(sensors)
            if kind == "weight-0 only":
                for k, w in enumerate(weights):
                    if w == 0.0:
                        values[k] = reading(k)
            elif kind == "informative":
                k = rng.choice([k for k, w in enumerate(weights) if w > 0.0])
                values[k] = reading(k)
                values = [v if v is not None or rng.random() < 0.5 else reading(j) for j, v in enumerate(values)]
            elif kind == "infinite":
                values = [reading(j) if rng.random() < 0.5 else None for j in range(len(sensors))]
                values[rng.randrange(len(sensors))] = float("inf") if rng.random() < 0.5 else float("-inf")
            can_inform = any(v is not None and math.isfinite(v) for v, w in zip(values, weights) if w > 0.0)
            fails = kind == "infinite"
            want_zero = fails or (uninformed >= limit and not can_inform)
            base = commands.count()
            pub.publish(array(values))
            if not wait_until(lambda: commands.count() > base, 3.0):
                bad.append("period %d (%s): no command" % (period, kind))
                break
            got = list(commands.items[base][1].data)
            if all(v == 0.0 for v in got) != want_zero:
                bad.append("period %d (%s, %d uninformed before): command %s, want %s" %
                           (period, kind, uninformed, got, "zero" if want_zero else "the replay's"))
            uninformed = 0 if (can_inform and not fails) else uninformed + 1
            time.sleep(0.1)  # one period: no message is held by the rate limit
        d = diag_after(diagnostics, ns, time.monotonic())
        check("blind periods (limit %d, seed %d, %s): every command follows the rule" % (limit, seed, kinds),
              not bad and d is not None and int(d["messages coalesced by the step rate limit"]) == 0,
              "; ".join(bad[:4]) + (" diagnostics %s" % d))
    finally:
        node.stop()
        commands.close()
        diagnostics.close()
        pub.unregister()


# --------------------------------------------------------------------------
# A sensor at ~rate with jitter (up to 15 % of a period either way) is stepped
# on every message with ~step_on_message, none held by the rate limit.
def test_jitter(env, seed):
    import random
    case_name = "case-7.json"
    case = env.case(case_name)
    ns = "jitter"
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "rate": 10.0, "sensor_timeout": 0.5,
                                    "step_on_message": True, "stop_on_finish": False,
                                    "diagnostic_period": 0.1}, ns)
    rng = random.Random(seed)
    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(commands.sub)
        time.sleep(0.3)
        # A first reading before the counted ones: until then the input is stale and
        # the ~rate timer sends zero commands of its own.
        warm = commands.count()
        pub.publish(array(case["observations"][0]))
        wait_until(lambda: commands.count() > warm, 3.0)
        time.sleep(0.2)
        base = commands.count()
        start = time.monotonic() + 0.05
        n = 60
        for k in range(n):
            at = start + 0.1 * k + rng.uniform(-0.015, 0.015)
            time.sleep(max(0.0, at - time.monotonic()))
            pub.publish(array(case["observations"][k % len(case["observations"])]))
        wait_until(lambda: commands.count() >= base + n, 3.0)
        time.sleep(0.3)
        d = diag_after(diagnostics, ns, time.monotonic())
        held = int(d["messages coalesced by the step rate limit"]) if d else -1
        check("jitter: %d messages at 10 Hz +- 15 ms: one command each, none held (%d commands, %d held)"
              % (n, commands.count() - base, held), commands.count() - base == n and held == 0,
              "diagnostics %s" % d)
    finally:
        node.stop()
        commands.close()
        diagnostics.close()
        pub.unregister()


# --------------------------------------------------------------------------
# Under /use_sim_time the rate limit follows /clock: a simulator stepping in
# lockstep faster than real time gets one command per sensors message.
def test_sim_time_lockstep(env):
    from rosgraph_msgs.msg import Clock
    case_name = "case-7.json"
    case = env.case(case_name)
    ns = "simtime"
    clock = rospy.Publisher("/clock", Clock, queue_size=10)
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    rospy.set_param("/use_sim_time", True)
    node = env.run_node(ns, "btr", {"demos": env.case_path(case_name), "rate": 10.0, "sensor_timeout": 0.5,
                                    "step_on_message": True, "stop_on_finish": False}, ns)
    sim = 1000.0

    def tick(t):
        clock.publish(Clock(clock=rospy.Time.from_sec(t)))

    try:
        end = time.monotonic() + 15
        while time.monotonic() < end and not (pub.get_num_connections() and commands.sub.get_num_connections()
                                                and clock.get_num_connections()):
            tick(sim)
            time.sleep(0.05)
        tick(sim)
        time.sleep(0.5)
        # A first reading before the counted steps: until the node has one, a /clock
        # tick that reaches it before the sensors message finds the input stale, and
        # the watchdog rightly sends a zero command of its own.
        warm = commands.count()
        pub.publish(array(case["observations"][0]))
        wait_until(lambda: commands.count() > warm, 3.0)
        time.sleep(0.2)
        base = commands.count()
        start = time.monotonic()
        observations = case["observations"][1:]
        n = len(observations)
        answered = 0
        for i, obs in enumerate(observations):
            sim += 0.1
            tick(sim)
            pub.publish(array(obs))
            if not wait_until(lambda: commands.count() > base + i, 3.0):
                break
            answered += 1
        took = time.monotonic() - start
        time.sleep(0.3)
        check("sim time: %d lockstep steps of 0.1 s simulated time in %.2f s of wall time, one command each"
              % (answered, took), answered == n and commands.count() - base == n and took < n * 0.1,
              "%d answered of %d, %d commands" % (answered, n, commands.count() - base))
    finally:
        node.stop()
        rospy.delete_param("/use_sim_time")
        commands.close()
        pub.unregister()
        clock.unregister()


# --------------------------------------------------------------------------
# The lost detector (SPEC section 16) and the stop, on a demo set calibrated
# as a user would: repeated demonstrations of one path, `btr calibrate`
# setting lost_threshold (SPEC section 17), btr_node loading the calibrated
# file with ~stop_when_lost at its default. Readings of a fresh run along the
# path, then readings no demonstration explains (each sensor far from every
# demonstration), back on the path, off it again. The node's surprise, lost
# state and commands must be btr replay's on the same file and readings, step
# by step; with the stop the commands are zero from the step found lost until
# ~start once tracking again, or ~reset; the diagnostics say ERROR and why;
# the posterior picture is checked pixel by pixel and saved through
# image_view's image_saver.
LOST_LENGTHS = [50, 44, 38, 47]
LOST_RUN = 50  # the fresh run along the path
LOST_OFF = [0.95, 0.95]  # sensor a 8 sigma above the demonstrations' highest, b 16 sigma


def lost_path(n, rng):
    """One run along the demonstrated path, n samples: sensors and motors with noise (a third of sigma)."""
    sensors, motors = [], []
    for t in range(n):
        u = t / (n - 1.0)
        sensors.append([0.2 + 0.5 * u + rng.gauss(0, 0.01), 0.3 + 0.15 * math.sin(math.pi * u) + rng.gauss(0, 0.01)])
        motors.append([0.3 + 0.2 * u + rng.gauss(0, 0.01), 0.5 - 0.3 * u + rng.gauss(0, 0.01)])
    return sensors, motors


def lost_demo_set():
    """Demonstrations of one path (uncalibrated), and a fresh run along it, from the test's seed."""
    rng = random.Random(SEED)
    demos = []
    for n in LOST_LENGTHS:
        sensors, motors = lost_path(n, rng)
        demos.append({"sensors": sensors, "motors": motors})
    channels = [{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.03},
                {"name": "b", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.03},
                {"name": "m0", "kind": "motor", "min": -1, "max": 1},
                {"name": "m1", "kind": "motor", "min": -1, "max": 1}]
    return {"channels": channels, "demos": demos, "params": {}}, lost_path(LOST_RUN, rng)[0]


def btr_replay_records(env, demo_set, observations, tag):
    path = env.path(tag + "-case.json")
    with open(path, "w") as f:
        json.dump(dict(demo_set, observations=observations), f)
    out = subprocess.run([env.btr, "replay", path], stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=60)
    return [json.loads(line) for line in out.stdout.decode().splitlines() if line.strip()]


def window_means(surprises, window=5):
    return [sum(surprises[max(0, i - window + 1):i + 1]) / len(surprises[max(0, i - window + 1):i + 1])
            for i in range(len(surprises))]


def calibrated_by_btr(env):
    """The demo set calibrated by `btr calibrate` (its output file, loaded), btr calibrate's
    summary, the readings the node is fed (on the path, off it, back, one more on the path,
    off again) and btr replay's records on the calibrated file and those readings."""
    demo_set, run = lost_demo_set()
    plain, calibrated = env.path("lost-plain.json"), env.path("lost-demos.json")
    with open(plain, "w") as f:
        json.dump(demo_set, f)
    out = subprocess.run([env.btr, "calibrate", plain, "--out", calibrated], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, timeout=120)
    summary = out.stdout.decode()
    if out.returncode != 0:
        return None, summary, None, None
    with open(calibrated) as f:
        demo_set = json.load(f)
    readings = run[:15] + [LOST_OFF] * 8 + run[15:45] + [run[45]] + [LOST_OFF] * 8
    return demo_set, summary, readings, btr_replay_records(env, demo_set, readings, "lost-calibrated")


# The picture's layout and colours (src/posterior_image.hpp), restated.
SCALE = [(20, 11, 52), (101, 21, 110), (188, 55, 84), (249, 142, 9), (252, 255, 164)]
MARKER, PAST_END, NOTHING = (0, 255, 0), (48, 48, 48), (0, 0, 0)


def on_scale(rgb):
    """True when rgb is within a step of the colour scale (linear between anchors)."""
    for lo, hi in zip(SCALE, SCALE[1:]):
        for k in range(65):
            f = k / 64.0
            if all(abs(rgb[j] - (lo[j] + f * (hi[j] - lo[j]))) <= 3 for j in range(3)):
                return True
    return False


def png_pixels(path):
    """(width, height, rows of (r, g, b)) of an 8-bit RGB or BGR-saved PNG, decoded here (zlib only)."""
    import zlib
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, width = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            if depth != 8 or colour != 2:
                raise ValueError("not 8-bit RGB (depth %d, colour type %d)" % (depth, colour))
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw, stride, rows, prev = zlib.decompress(idat), 3 * width, [], bytearray(3 * width)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - 3] if x >= 3 else 0
            b, c = prev[x], prev[x - 3] if x >= 3 else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[3 * x:3 * x + 3]) for x in range(width)])
        prev = line
    return width, height, rows


def check_picture(msg, diag, what):
    """The pixels of a posterior picture against its stated rule and the node's diagnostics."""
    longest, demos = max(LOST_LENGTHS), len(LOST_LENGTHS)
    col_px, row_px = max(1, 320 // longest), max(1, 160 // demos)
    check("%s: rgb8, one band per demonstration, one column per sample (%d x %d px a cell)" % (what, col_px, row_px),
          msg.encoding == "rgb8" and msg.width == longest * col_px and msg.height == demos * row_px and
          msg.step == 3 * msg.width and len(msg.data) == msg.step * msg.height,
          "%s %dx%d step %d, %d bytes" % (msg.encoding, msg.width, msg.height, msg.step, len(msg.data)))
    data = bytes(msg.data)

    def pixel(d, s, y, x):
        return tuple(data[3 * ((d * row_px + y) * msg.width + s * col_px + x):][:3])

    def cell(d, s, inside=False):  # the colour of a cell (of its inside), each of its pixels alike
        ys, xs = (range(1, row_px - 1), range(1, col_px - 1)) if inside else (range(row_px), range(col_px))
        colours = {pixel(d, s, y, x) for y in ys for x in xs}
        return colours.pop() if len(colours) == 1 else None
    demo, sample = int(diag["most likely demonstration"]), int(diag["most likely sample"])
    with_marker = [(d, s) for d in range(demos) for s in range(longest)
                   if any(pixel(d, s, y, x) == MARKER for y in range(row_px) for x in range(col_px))]
    frame = all(pixel(demo, sample, y, x) == MARKER for y in range(row_px) for x in range(col_px)
                if y in (0, row_px - 1) or x in (0, col_px - 1))
    inside = cell(demo, sample, inside=True)
    check("%s: the most likely cell (demonstration %d, sample %d) framed in green, its colour inside, nothing "
          "else green" % (what, demo, sample),
          with_marker == [(demo, sample)] and frame and inside is not None and on_scale(inside),
          "green in %s, frame %s, inside %s" % (with_marker, frame, inside))
    want = [(demo, sample)]
    past = [(d, s) for d in range(demos) for s in range(LOST_LENGTHS[d], longest)]
    check("%s: past the end of the shorter demonstrations, grey" % what,
          all(cell(d, s) == PAST_END for d, s in past), "cells %s" % [cell(d, s) for d, s in past][:5])
    live = [(d, s) for d in range(demos) for s in range(LOST_LENGTHS[d]) if (d, s) not in want]
    off = [(d, s, cell(d, s)) for d, s in live if cell(d, s) != NOTHING and not on_scale(cell(d, s))]
    shown = [1 for d, s in live if cell(d, s) != NOTHING]
    check("%s: every other cell black (no mass) or on the log colour scale, %d of them coloured" % (what, len(shown)),
          not off and shown, "off the scale: %s" % off[:5])
    return data


def test_lost(env):
    demo_set, summary, readings, expected = calibrated_by_btr(env)
    if not check("lost: btr calibrate writes the demo set with lost_threshold, lost_level and lost_margin",
                 demo_set is not None and all(k in demo_set["params"] for k in
                                              ("lost_threshold", "lost_level", "lost_margin")),
                 "btr calibrate said:\n%s" % summary):
        return
    h = demo_set["params"]["lost_threshold"]
    lost = [r["lost"] for r in expected]
    lost_at = next((i for i in range(15, 23) if lost[i]), None)
    back_at = next((i for i in range(23, 53) if not lost[i]), None)
    again_at = next((i for i in range(54, 62) if lost[i]), None)
    if not check("lost: btr replay on the calibrated file (threshold %.4f) tracks the fresh run, finds the readings "
                 "off the path lost (from step %s), tracking back on it (from %s), lost off it again (from %s)"
                 % (h, lost_at, back_at, again_at),
                 len(expected) == len(readings) and not any(lost[:15]) and lost_at is not None and
                 back_at is not None and not any(lost[back_at:54]) and again_at is not None,
                 "lost per step %s; btr calibrate said:\n%s" % (lost, summary)):
        return
    path = env.path("lost-demos.json")  # btr calibrate's output, as written
    ns = "lost"
    topics = {"command": Float64MultiArray, "surprise": Float64, "lost_statistic": Float64, "lost": Bool}
    got = {k: Collector("/%s/%s" % (ns, k), t) for k, t in topics.items()}
    images = Collector("/%s/btr/posterior_image" % ns, Image)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    # ~stop_when_lost not given: on, since the demo set has a lost_threshold.
    node = env.run_node(ns, "btr", {"demos": path, "step_on_message": True, "sensor_timeout": 30.0,
                                    "stop_on_finish": False, "diagnostic_period": 0.1,
                                    "posterior_image_rate": 5.0}, ns)
    saver = None
    try:
        start, reset = service(ns, "btr", "start"), service(ns, "btr", "reset")
        connected(pub)
        connected(got["command"].sub)
        connected(images.sub)
        time.sleep(0.3)
        base = {k: c.count() for k, c in got.items()}

        def step(values):
            n = got["command"].count()
            pub.publish(array(values))
            wait_until(lambda: got["command"].count() > n and got["surprise"].count() > n - base["command"]
                       + base["surprise"], 5.0)
            return list(got["command"].last().data)

        def commands_match(commands, records, stopped_from):
            """The replay's commands before stopped_from (a step of records), zero commands from it on."""
            want = [r["command"] if i < stopped_from else [0.0, 0.0] for i, r in enumerate(records)]
            return len(commands) == len(want) and all(
                len(g) == 2 and all(close(a, b) for a, b in zip(g, w)) for g, w in zip(commands, want))

        commands = [step(r) for r in readings[:23]]
        time.sleep(0.3)
        surprises = [m.data for _, m in got["surprise"].items[base["surprise"]:]]
        check("lost: the surprise topic is btr replay's, step by step (SPEC section 12 tolerance)",
              len(surprises) == 23 and all(close(g, e["surprise"]) for g, e in zip(surprises, expected)),
              "got %s, want %s" % (surprises[:25], [e["surprise"] for e in expected[:23]]))
        statistic = got["lost_statistic"].last().data
        check("lost: lost_statistic is the window mean", close(statistic, window_means(
            [e["surprise"] for e in expected[:23]])[-1]), "got %s" % statistic)
        lost_msgs = [m.data for _, m in got["lost"].items]
        check("lost: the lost topic (latched, on change) says false, then true", lost_msgs == [False, True],
              "got %s" % lost_msgs)
        check("lost: btr replay's commands along the fresh run, zero commands from step %d, the one btr replay "
              "finds lost" % lost_at, commands_match(commands, expected[:23], lost_at), "got %s" % commands)
        d = diag_after(diagnostics, ns, time.monotonic())
        status = None
        for _, msg in reversed(diagnostics.items):
            status = next((st for st in msg.status if ns in st.name and "replay" in st.name), None)
            if status is not None:
                break
        check("lost: diagnostics ERROR, naming the calibrated threshold and how to resume",
              d and status is not None and status.level == 2 and "lost" in status.message and
              "lost_threshold" in status.message and "~reset" in status.message and d["lost"] == "True" and
              d["stop when lost"] == "True" and abs(float(d["lost threshold"]) - h) <= 1e-3 * abs(h),
              "status %s: %s; %s" % (status and status.level, status and status.message, d))
        # The picture: the node is steady (no readings come), so every frame is the same.
        n_images = images.count()
        wait_until(lambda: images.count() > n_images + 1, 5.0)
        frame = images.last()
        d = diag_after(diagnostics, ns, time.monotonic())
        data = check_picture(frame, d, "lost: ~posterior_image") if frame is not None else None
        check("lost: ~posterior_image published while subscribed", frame is not None, "no picture")
        png = env.path("lost-posterior.png")
        for old in glob.glob(env.path("lost-posterior*.png")):
            os.remove(old)
        saver = Process(["rosrun", "image_view", "image_saver", "image:=/%s/btr/posterior_image" % ns,
                         "_filename_format:=%s" % env.path("lost-posterior-%04i.png"), "__name:=lost_saver"],
                        env.path("lost-saver.log"))
        saved = env.path("lost-posterior-0000.png")
        wait_until(lambda: os.path.exists(saved) and os.path.getsize(saved) > 0, 20.0)
        time.sleep(0.5)
        saver.stop()
        saver = None
        pixels = None
        try:
            width, height, pixels = png_pixels(saved)
            flat = bytes(v for row in pixels for px in row for v in px)
        except Exception as e:
            flat, width, height = str(e), 0, 0
        check("lost: image_view's image_saver saved the picture as published (%s)" % saved,
              data is not None and flat == data and (width, height) == (frame.width, frame.height),
              "decoded %s" % (flat if isinstance(flat, str) else "%dx%d, differs" % (width, height)))
        if os.path.exists(saved):
            os.replace(saved, png)
        for extra in glob.glob(env.path("lost-posterior-*.png")):
            os.remove(extra)
        res = start()
        check("lost: ~start is refused while the detector reads lost", not res.success and "still lost" in res.message,
              "%s" % res)
        back = [step(r) for r in readings[23:53]]
        check("lost: back on the path the detector reads tracking (from step %d, as btr replay), and the stop holds "
              "(zero commands)" % back_at, got["lost"].last().data is False and commands_match(back, expected[23:53], 0),
              "lost %s, commands %s" % (got["lost"].last().data, back[-3:]))
        res = start()
        after = [step(readings[53])]
        check("lost: ~start once tracking resumes the replay's commands (btr replay's at step 53)",
              res.success and "resumed" in res.message and commands_match(after, expected[53:54], 1),
              "%s, then %s, want %s" % (res, after, expected[53]["command"]))
        again = [step(r) for r in readings[54:62]]
        check("lost: off the path again, btr replay's commands until step %d, zero from it on" % again_at,
              got["lost"].last().data is True and commands_match(again, expected[54:62], again_at - 54),
              "lost %s, commands %s" % (got["lost"].last().data, again))
        time.sleep(0.3)
        surprises = [m.data for _, m in got["surprise"].items[base["surprise"]:]]
        check("lost: the surprise topic is btr replay's on all %d readings" % len(readings),
              len(surprises) == len(readings) and all(close(g, e["surprise"]) for g, e in zip(surprises, expected)),
              "%d surprises; first differing %s" % (len(surprises), next(
                  ((i, g, e["surprise"]) for i, (g, e) in enumerate(zip(surprises, expected))
                   if not close(g, e["surprise"])), None)))
        lost_msgs = [m.data for _, m in got["lost"].items]
        check("lost: the lost topic says false, true, false, true", lost_msgs == [False, True, False, True],
              "got %s" % lost_msgs)
        res = reset()
        first = step(readings[0])
        check("lost: ~reset lifts the stop and starts the replay again (btr replay's step 0)",
              res.success and got["lost"].last().data is False and commands_match([first], expected[:1], 1) and
              close(got["surprise"].last().data, expected[0]["surprise"]),
              "%s, then %s (lost %s)" % (res, first, got["lost"].last().data))
    finally:
        if saver is not None:
            saver.stop()
        node.stop()
        for c in list(got.values()) + [images, diagnostics]:
            c.close()
        pub.unregister()

    # Without the stop (~stop_when_lost false), the threshold given through
    # ~params on a demo set without one: found lost, reported, still moving.
    plain = dict(demo_set, params={})
    path = env.path("lost-uncalibrated.json")
    with open(path, "w") as f:
        json.dump(plain, f)
    ns = "lost_report"
    commands_c, lost_c = Collector("/%s/command" % ns, Float64MultiArray), Collector("/%s/lost" % ns, Bool)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.run_node(ns, "btr", {"demos": path, "step_on_message": True, "sensor_timeout": 30.0,
                                    "stop_on_finish": False, "diagnostic_period": 0.1, "stop_when_lost": False,
                                    "params": {"lost_threshold": h}}, ns)
    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(commands_c.sub)
        time.sleep(0.3)
        base, out = commands_c.count(), []
        for i, r in enumerate(readings[:23]):
            pub.publish(array(r))
            wait_until(lambda: commands_c.count() > base + i, 5.0)
            out.append(list(commands_c.last().data))
        d = diag_after(diagnostics, ns, time.monotonic())
        status = None
        for _, msg in reversed(diagnostics.items):
            status = next((st for st in msg.status if ns in st.name and "replay" in st.name), None)
            if status is not None:
                break
        check("lost without the stop: ~params/lost_threshold applies, lost reported, the replay's commands sent",
              lost_c.last() is not None and lost_c.last().data is True and
              all(close(a, b) for g, e in zip(out, expected) for a, b in zip(g, e["command"])) and len(out) == 23,
              "lost %s, commands %s" % (lost_c.last(), out[-3:]))
        check("lost without the stop: diagnostics WARN, saying it is not stopping",
              status is not None and status.level == 1 and "~stop_when_lost is off" in status.message and
              d and d["stop when lost"] == "False", "%s: %s" % (status and status.level, status and status.message))
    finally:
        node.stop()
        for c in (commands_c, lost_c, diagnostics):
            c.close()
        pub.unregister()


# The picture costs nothing without a subscriber: none is drawn (counted in
# the diagnostics). Its cost with one, on the step loop: the time from a
# sensors message to its command, a few hundred steps each way, side by side.
def test_image_cost(env):
    demo_set, _ = lost_demo_set()
    path = env.path("cost-demos.json")
    with open(path, "w") as f:
        json.dump(demo_set, f)
    ns = "image_cost"
    commands = Collector("/%s/command" % ns, Float64MultiArray)
    diagnostics = Collector("/diagnostics", DiagnosticArray)
    pub = rospy.Publisher("/%s/sensors" % ns, Float64MultiArray, queue_size=100)
    node = env.run_node(ns, "btr", {"demos": path, "step_on_message": True, "sensor_timeout": 30.0, "rate": 100.0,
                                    "stop_on_finish": False, "diagnostic_period": 0.2,
                                    "posterior_image_rate": 10.0}, ns)
    images = None
    try:
        service(ns, "btr", "reset")
        connected(pub)
        connected(commands.sub)
        time.sleep(0.3)
        path0 = demo_set["demos"][0]["sensors"]

        def latencies(n):
            out = []
            for i in range(n):
                k = commands.count()
                t = time.monotonic()
                pub.publish(array(path0[i % len(path0)]))
                if wait_until(lambda: commands.count() > k, 2.0, period=0.0005):
                    out.append(commands.items[k][0] - t)
                time.sleep(0.012)
            return sorted(out)
        rounds = []
        for _ in range(2):
            quiet = latencies(150)
            d_quiet = diag_after(diagnostics, ns, time.monotonic())
            images = Collector("/%s/btr/posterior_image" % ns, Image)
            connected(images.sub)
            looked = latencies(150)
            images.close()
            images = None
            time.sleep(0.3)
            rounds.append((quiet, looked, d_quiet))
        quiet = sorted(sum((r[0] for r in rounds), []))
        looked = sorted(sum((r[1] for r in rounds), []))
        med = lambda v: v[len(v) // 2] * 1e3 if v else float("nan")
        d = diag_after(diagnostics, ns, time.monotonic())
        print("image cost: step-loop time (sensors to command) median %.3f ms without a subscriber, %.3f ms with "
              "one at 10 pictures/s (%d and %d steps, alternating); picture mean %s ms"
              % (med(quiet), med(looked), len(quiet), len(looked), d and d.get("posterior image mean time (ms)")),
              flush=True)
        check("image cost: no picture drawn before anyone subscribed, pictures while subscribed",
              rounds[0][2] is not None and rounds[0][2]["posterior images published"] == "0" and
              d is not None and int(d["posterior images published"]) > 0,
              "before %s, after %s" % (rounds[0][2], d))
        check("image cost: every reading answered (%d and %d)" % (len(quiet), len(looked)),
              len(quiet) == 300 and len(looked) == 300, "")
    finally:
        if images is not None:
            images.close()
        node.stop()
        commands.close()
        diagnostics.close()
        pub.unregister()


# --------------------------------------------------------------------------
# Bad parameters and bad demo sets: non-zero exit with a message naming the problem.
def test_bad_parameters(env):
    case = env.case_path("case-7.json")
    garbage = env.path("garbage.json")
    with open(garbage, "w") as f:
        f.write("{ this is not json")
    empty = env.path("no-demos.json")
    with open(empty, "w") as f:
        json.dump({"channels": env.case("case-7.json")["channels"], "demos": []}, f)
    missing = env.path("does-not-exist.json")
    os.makedirs(env.path("confined"), exist_ok=True)
    with open(env.path("outside.csv"), "w") as f:
        f.write("s0,s1,s2,s3,m0,m1\n0,0,0,0,0,0\n0.1,0.1,0.1,0.1,0.1,0.1\n")
    escaping = env.path("confined/demos.json")
    with open(escaping, "w") as f:
        json.dump({"channels": env.case("case-7.json")["channels"], "demos": [{"file": "../outside.csv"}]}, f)
    laser = {"type": "laser_sectors", "topic": "scan", "max_range": 3.0,
             "sectors": [{"channel": "s0", "from": -0.5}]}
    cases = [
        ("missing demo file", {"demos": missing}, ["cannot load the demo set (~demos)", missing]),
        ("unparsable demo file", {"demos": garbage}, ["cannot load the demo set (~demos)", garbage, "line 1"]),
        ("demo set without demonstrations", {"demos": empty}, ["cannot replay", empty]),
        ("demo file outside the demo set's folder", {"demos": escaping},
         ["cannot load the demo set (~demos)", "outside the demo set's folder"]),
        ("no ~demos", {}, ["~demos", "required"]),
        ("negative ~rate", {"demos": case, "rate": -1.0}, ["~rate", "positive"]),
        ("~rate not a number", {"demos": case, "rate": "fast"}, ["~rate must be a number"]),
        ("zero ~sensor_timeout", {"demos": case, "sensor_timeout": 0.0}, ["~sensor_timeout"]),
        ("unknown ~mode", {"demos": case, "mode": "teach"}, ["~mode", "teach"]),
        ("~twist_linear not a motor", {"demos": case, "twist_linear": "s0"}, ["~twist_linear", "'s0'", "motor"]),
        ("adapter sector without 'to'", {"demos": case, "adapters": [laser]}, ["~adapters[0].sectors[0]", "'to'"]),
        ("adapter of unknown type", {"demos": case, "adapters": [{"type": "sonar"}]}, ["~adapters[0].type", "sonar"]),
        ("adapter channel not a sensor", {"demos": case, "adapters": [
            {"type": "imu_tilt", "roll": "m0"}]}, ["~adapters[0].roll", "'m0'", "not a sensor channel"]),
        ("misspelt private parameter", {"demos": case, "sensor_timout": 1.0},
         ["unknown parameter 'sensor_timout'; did you mean 'sensor_timeout'?"]),
        ("misspelt laser adapter key", {"demos": case, "adapters": [dict(laser, max_rnage=3.0)]},
         ["~adapters[0]", "unknown key 'max_rnage'; did you mean 'max_range'?"]),
        ("misspelt sector key", {"demos": case, "adapters": [
            dict(laser, sectors=[{"channel": "s0", "from": -0.5, "too": 0.5}])]},
         ["~adapters[0].sectors[0]", "unknown key 'too'; did you mean 'to'?"]),
        ("misspelt imu adapter key", {"demos": case, "adapters": [{"type": "imu_tilt", "rol": "s0"}]},
         ["~adapters[0]", "unknown key 'rol'; did you mean 'roll'?"]),
        ("misspelt adapter type", {"demos": case, "adapters": [{"type": "laser_sector"}]},
         ["did you mean 'laser_sectors'?"]),
        ("negative ~max_blind_steps", {"demos": case, "max_blind_steps": -1}, ["~max_blind_steps"]),
        # The lost stop and the library's parameters (~params, keys from the library's listing).
        ("~stop_when_lost without a calibration", {"demos": case, "stop_when_lost": True},
         ["~stop_when_lost is true", "no lost_threshold"]),
        ("misspelt library parameter", {"demos": case, "params": {"alpah": 0.1}},
         ["unknown library parameter '~params/alpah'; did you mean '~params/alpha'?"]),
        ("library parameter the library refuses", {"demos": case, "params": {"lost_window": 0}},
         ["parameter ~params/lost_window", "lost_window"]),
        ("library parameter of the wrong kind", {"demos": case, "params": {"oversampling": 2.5}},
         ["parameter ~params/oversampling must be a whole number"]),
        ("library word parameter not a word", {"demos": case, "params": {"normalization": 1}},
         ["~params/normalization must be a string"]),
        ("~params not a map", {"demos": case, "params": 3}, ["~params must be a map"]),
        ("~posterior_image_rate too high", {"demos": case, "posterior_image_rate": 50.0},
         ["~posterior_image_rate must be", "got 50"]),
        # The two nodes: each refuses the other's parameters and mode.
        ("a record-only parameter in the replay node", {"demos": case, "teleop_input": "cmd_vel"},
         ["parameter ~teleop_input is a parameter of btr_record_node"]),
        ("~record_path in the replay node", {"demos": case, "record_path": env.path("x.csv")},
         ["parameter ~record_path is a parameter of btr_record_node"]),
        ("~mode record in the replay node", {"demos": case, "mode": "record"},
         ["~mode is 'record'", "btr_record_node"]),
    ]
    record_cases = [
        ("record node without ~record_path", {"demos": case}, ["~record_path", "required"]),
        ("misspelt parameter in the record node", {"demos": case, "record_path": env.path("x.csv"),
                                                   "teleop_inptu": "teleop"},
         ["unknown parameter 'teleop_inptu'; did you mean 'teleop_input'?"]),
        ("record from cmd_vel with unmapped motors", {"demos": case, "record_path": env.path("x.csv"),
                                                      "teleop_input": "cmd_vel", "twist_linear": "m0"},
         ["unmapped: m1"]),
        ("a replay-only parameter in the record node", {"demos": case, "record_path": env.path("x.csv"),
                                                         "stop_on_finish": False},
         ["parameter ~stop_on_finish is a parameter of btr_node"]),
        ("~stop_when_lost in the record node", {"demos": case, "record_path": env.path("x.csv"),
                                                "stop_when_lost": False},
         ["parameter ~stop_when_lost is a parameter of btr_node"]),
        ("~mode replay in the record node", {"demos": case, "record_path": env.path("x.csv"), "mode": "replay"},
         ["~mode is 'replay'", "btr_node"]),
    ]
    runs = [(what, params, needles, False) for what, params, needles in cases]
    runs += [(what, params, needles, True) for what, params, needles in record_cases]
    for i, (what, params, needles, record) in enumerate(runs):
        node = env.run_node("bad%d" % i, "btr", params, "bad%d" % i, record=record)
        status = node.wait(20)
        if status is None:
            node.stop()
        text = node.output()
        node.stop()
        missing_words = [n for n in needles if n not in text]
        check("bad input: %s%s -> exit %s with a message" % (what, " (btr_record_node)" if record else "", status),
              status not in (None, 0) and not missing_words,
              "status %s, missing %s in output:\n%s" % (status, missing_words, text.strip()))


def test_node_help(env):
    for node, name, own, other in ((env.node, "btr_node", "~max_blind_steps", "~teleop_input"),
                                   (env.record_node, "btr_record_node", "~teleop_input", "~max_blind_steps")):
        out = subprocess.run([node, "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=10)
        text = out.stdout.decode()
        check("%s --help: exit 0 and its own parameters listed" % name,
              out.returncode == 0 and own in text and other not in text, "status %s: %s" % (out.returncode, text))
        if node == env.node:
            check("btr_node --help: the lost stop, the picture and the library's parameters (its listing) named",
                  all(w in text for w in ("~stop_when_lost", "~posterior_image_rate", "~params", "lost_threshold",
                                          "lost_window (whole number)", "normalization (word)", "theta_tau")),
                  text)


ENV = None  # set by main() from the command line


class NodeTest(unittest.TestCase):
    """One test per behaviour; each runs its checks and fails with those that failed."""

    def run_checks(self, test, *args):
        del CHECKS[:]
        test(ENV, *args)
        self.assertTrue(CHECKS, "the test made no check")
        failed = [what for ok, what in CHECKS if not ok]
        self.assertFalse(failed, "\n".join(failed))

    @classmethod
    def tearDownClass(cls):
        stop_all()

    def test_replay_golden_case_7(self):
        self.run_checks(test_replay_golden, "case-7.json")

    def test_replay_golden_original_test(self):
        self.run_checks(test_replay_golden, "original-test.json")

    def test_stop_on_finish_and_reset(self):
        self.run_checks(test_stop_on_finish_and_reset)

    def test_stale_timer(self):
        self.run_checks(test_stale, False)

    def test_stale_step_on_message(self):
        self.run_checks(test_stale, True)

    def test_library_error(self):
        self.run_checks(test_library_error)

    def test_record_live(self):
        self.run_checks(test_record_live)

    def test_record_rosbag(self):
        self.run_checks(test_record_rosbag)

    def test_example_config(self):
        self.run_checks(test_example_config)

    def test_hostile_inputs(self):
        self.run_checks(test_hostile_inputs)

    def test_blind_steps(self):
        self.run_checks(test_blind_steps)

    def test_blind_interleavings_limit_1(self):
        self.run_checks(test_blind_interleavings, SEED + 1, 1)

    def test_blind_interleavings_limit_4(self):
        self.run_checks(test_blind_interleavings, SEED + 4, 4)

    def test_jitter(self):
        self.run_checks(test_jitter, SEED)

    def test_step_rate_limit(self):
        self.run_checks(test_step_rate_limit)

    def test_sim_time_lockstep(self):
        self.run_checks(test_sim_time_lockstep)

    def test_node_help(self):
        self.run_checks(test_node_help)

    def test_lost(self):
        self.run_checks(test_lost)

    def test_image_cost(self):
        self.run_checks(test_image_cost)

    def test_bad_parameters(self):
        self.run_checks(test_bad_parameters)


SEED = int(os.environ.get("BTR_TEST_SEED", "1"))


def main():
    global ENV
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--node", required=True, help="btr_node executable")
    parser.add_argument("--record-node", required=True, help="btr_record_node executable")
    parser.add_argument("--btr", required=True, help="btr command-line tool (for btr check)")
    parser.add_argument("--golden", required=True, help="directory of the golden case files")
    parser.add_argument("--work", required=True, help="scratch directory")
    # rostest adds its own arguments (--gtest_output, --text, ROS remappings): they are its.
    args, _ = parser.parse_known_args(rospy.myargv()[1:])
    # Started in the background by a script, this process may inherit SIGINT
    # ignored: take both SIGINT and SIGTERM as "stop", so that every node this
    # test started is ended.
    def interrupted(signum, _frame):
        raise KeyboardInterrupt("signal %d" % signum)
    signal.signal(signal.SIGINT, interrupted)
    signal.signal(signal.SIGTERM, interrupted)
    ENV = Env(args)
    rospy.init_node("btr_node_test", anonymous=True, disable_signals=True)
    try:
        rostest.rosrun("btr_ros", "btr_node", NodeTest)
    finally:
        stop_all()


if __name__ == "__main__":
    main()
