#!/usr/bin/env python3
"""The simulated e-puck on ROS 1: runs `btr-sim robot ...` (the command after
`--`) and puts its robot on topics.

  sensors  std_msgs/Float64MultiArray  published: the 7 readings, one message per period
  teleop   std_msgs/Float64MultiArray  published (record): the scripted teleoperator's wheels
  command  std_msgs/Float64MultiArray  subscribed (replay): btr_node's wheel command
  finished std_msgs/Bool               subscribed (replay): btr_node's end test
  /clock   rosgraph_msgs/Clock         published in lockstep (run the nodes with /use_sim_time)

Recording calls ~recorder/start and ~recorder/stop around every demonstration;
replay calls ~replayer/reset before every trial. In lockstep the world waits
for btr_node's answer to each reading (at most ~timeout seconds of wall time:
then the period is missed); in real time it runs at 10 Hz on the wall clock and
the command in force is the last one received. ~stats names a JSON file for
the measured rates and latencies (sensors published -> command received).

  sim_bridge.py [_recorder:=/btr_record] [_replayer:=/btr] [_stats:=FILE] -- btr-sim robot replay ...
"""
import json
import os
import subprocess
import sys
import threading
import time
import warnings

import rospy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Float64MultiArray, MultiArrayDimension
from std_srvs.srv import Trigger

# Publishing without a queue is deliberate: publish() returns once the message
# is written, so a teleoperation command leaves before the reading that follows it.
warnings.filterwarnings("ignore", message="The publisher should be created with an explicit keyword argument")

KNOWN = {"recorder", "replayer", "stats", "timeout", "settle", "verify"}


def array(values, label):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(values), stride=len(values))]
    msg.data = list(values)
    return msg


# What each task's full training set reaches in `btr-sim eval` (sim/RESULTS.md):
# demonstrations, trials, success. A replay of a few demonstrations does worse.
FULL_SET = {
    "look": (10, 500, 87.6),
    "dead-end": (140, 500, 98.2),
    "go-to-room": (120, 400, 83.75),
    "complex": (120, 240, 42.5),
}


def in_context(task, demos):
    """The note that puts a result of `demos` demonstrations beside the full set's."""
    if task not in FULL_SET:
        return ""
    n, trials, success = FULL_SET[task]
    if demos >= n:
        return " (the full training set: %g %% success over %d trials in sim/RESULTS.md)" % (success, trials)
    return (" (%d of the task's %d training demonstrations, so expect fewer successes; the full set reaches "
            "%g %% over %d trials, sim/RESULTS.md)" % (demos, n, success, trials))


def percentiles(values):
    if not values:
        return None
    v = sorted(values)

    def q(p):
        return v[min(len(v) - 1, int(round(p * (len(v) - 1))))]

    return {"n": len(v), "min": v[0], "p50": q(0.5), "p90": q(0.9), "p99": q(0.99), "max": v[-1],
            "mean": sum(v) / len(v)}


class Bridge:
    def __init__(self, known=KNOWN):
        unknown = [k for k in rospy.get_param("~", {}) if k not in known]
        if unknown:
            raise ValueError("unknown parameter(s) %s; known: %s" % (", ".join("~" + k for k in unknown),
                                                                      ", ".join(sorted(known))))
        self.recorder = rospy.get_param("~recorder", "/btr_record")
        self.replayer = rospy.get_param("~replayer", "/btr")
        self.stats_path = rospy.get_param("~stats", "")
        self.timeout = float(rospy.get_param("~timeout", 5.0))
        self.settle = float(rospy.get_param("~settle", 0.005))
        self.verify = bool(rospy.get_param("~verify", True))
        if not self.timeout > 0 or not self.settle >= 0:
            raise ValueError("~timeout must be > 0 and ~settle >= 0 (seconds)")
        self.lock = threading.Condition()
        self.answers = []        # (receive time, command) of every command message, in order
        self.finished = False
        self.finished_changes = 0
        self.readings_sent = 0   # sensors messages published in this replay
        self.sensor_times = []   # publish times (wall) of the sensors messages
        self.latencies = []
        self.late = 0
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=None, latch=True)
        self.sensors_pub = rospy.Publisher("sensors", Float64MultiArray, queue_size=None)
        self.teleop_pub = rospy.Publisher("teleop", Float64MultiArray, queue_size=None)
        rospy.Subscriber("command", Float64MultiArray, self.on_command, queue_size=1000)
        rospy.Subscriber("finished", Bool, self.on_finished, queue_size=100)
        self.recording = None    # CSV path of the demonstration being recorded
        self.rows = 0

    def on_command(self, msg):
        with self.lock:
            self.answers.append((time.monotonic(), list(msg.data)))
            self.lock.notify_all()

    def on_finished(self, msg):
        with self.lock:
            self.finished = msg.data
            self.finished_changes += 1
            self.lock.notify_all()

    def wait(self, condition, seconds):
        end = time.monotonic() + seconds
        with self.lock:
            while not condition():
                left = end - time.monotonic()
                if left <= 0 or rospy.is_shutdown():
                    return False
                self.lock.wait(min(left, 0.05))
            return True

    def call(self, service, what):
        rospy.wait_for_service(service, timeout=30)
        res = rospy.ServiceProxy(service, Trigger)()
        if not res.success:
            raise RuntimeError("%s failed: %s" % (service, res.message))
        return res.message

    def publish_clock(self, t):
        msg = Clock()
        # whole nanoseconds, rounded: btr_node's timers expire on exact multiples of the period
        ns = int(round(t * 1e9))
        msg.clock = rospy.Time(ns // 1000000000, ns % 1000000000)
        self.clock_pub.publish(msg)

    def wait_for_peers(self, publishers, subscribers):
        def connected():
            return all(p.get_num_connections() > 0 for p in publishers) and \
                all(s.get_num_connections() > 0 for s in subscribers)
        end = time.monotonic() + 30
        while not connected():
            if time.monotonic() > end or rospy.is_shutdown():
                raise RuntimeError("no btr_node connected to %s within 30 s" %
                                   ", ".join(p.resolved_name for p in publishers + subscribers))
            time.sleep(0.01)

    # ---- the session ------------------------------------------------------

    def run(self, sim_command):
        """One session of the simulator started with `sim_command`; returns its exit status."""
        with self.lock:
            self.answers, self.sensor_times, self.latencies, self.late = [], [], [], 0
        self.sim = subprocess.Popen(sim_command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        try:
            while True:
                line = self.sim.stdout.readline()
                if not line:
                    break
                event = json.loads(line)
                try:
                    answer = self.handle(event)
                except Exception as e:  # reported to the simulator, which ends the session
                    answer = {"error": str(e)}
                self.sim.stdin.write(json.dumps(answer) + "\n")
                self.sim.stdin.flush()
        finally:
            status = self.sim.wait()
        self.write_stats()
        return status

    def handle(self, e):
        kind = e["event"]
        if kind == "hello":
            self.lockstep = e["clock"] == "lockstep"
            self.period = e["period"]
            self.phase = e["phase"]
            if self.phase == "record":
                subs = []
                pubs = [self.sensors_pub, self.teleop_pub]
                rospy.wait_for_service(self.recorder + "/start", timeout=30)
            else:
                pubs = [self.sensors_pub]
                subs = []
                rospy.wait_for_service(self.replayer + "/reset", timeout=30)
            if self.lockstep:
                self.publish_clock(0.0)
                pubs.append(self.clock_pub)
            self.wait_for_peers(pubs, subs)
            if self.phase == "replay":
                # our command subscription is connected once btr_node's publisher is known
                end = time.monotonic() + 30
                while not self.command_connected():
                    if time.monotonic() > end:
                        raise RuntimeError("btr_node's command topic did not connect within 30 s")
                    time.sleep(0.01)
            self.tick = time.monotonic()
            return {"ok": True}
        if kind == "demo_start":
            message = self.call(self.recorder + "/start", "start")
            self.recording = message.split("recording to ", 1)[-1].strip()
            self.rows = 0
            return {"ok": True}
        if kind == "sample":
            return self.sample(e)
        if kind == "demo_end":
            self.call(self.recorder + "/stop", "stop")
            if e["samples"] != self.rows and self.lockstep:
                raise RuntimeError("%s holds %d samples, the demonstration %d" %
                                   (self.recording, self.rows, e["samples"]))
            return {"ok": True}
        if kind == "trial_start":
            self.call(self.replayer + "/reset", "reset")
            if not self.wait(lambda: not self.finished, 5.0):
                raise RuntimeError("btr_node still reports finished after %s/reset" % self.replayer)
            if not self.lockstep:
                time.sleep(0.05)  # let zero commands sent during the reset go by
            with self.lock:
                self.base = len(self.answers)
            self.readings_sent = 0
            self.tick = time.monotonic()
            return {"ok": True}
        if kind == "sensors":
            return self.reading(e)
        if kind in ("trial_end", "end"):
            return {"ok": True}
        raise RuntimeError("unknown event %r" % kind)

    def command_connected(self):
        # rospy exposes the subscriber's connections through its topic implementation
        impl = rospy.impl.registration.get_topic_manager().get_subscriber_impl(rospy.resolve_name("command"))
        return impl is not None and impl.has_connections()

    def next_tick(self):
        """Real time: sleep to the end of the current period (absolute schedule)."""
        self.tick += self.period
        delay = self.tick - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -self.period:
            self.tick = time.monotonic()  # fell behind: no burst to catch up

    def sample(self, e):
        if self.lockstep:
            self.publish_clock(e["time"])
        self.teleop_pub.publish(array(e["teleop"], "motors"))
        time.sleep(self.settle)
        self.sensors_pub.publish(array(e["sensors"], "sensors"))
        self.sensor_times.append(time.monotonic())
        if self.lockstep:
            row = self.wait_for_row()
            if self.verify:
                want = list(e["sensors"]) + list(e["teleop"])
                if row[-len(want):] != want:
                    raise RuntimeError("%s row %d is %s, expected %s (reading %d of the demonstration)" %
                                       (self.recording, self.rows, row, want, e["step"]))
        else:
            self.rows += 1
            self.next_tick()
        return {"ok": True}

    def wait_for_row(self):
        """Lockstep recording: the recorder has written the row of the reading just sent."""
        end = time.monotonic() + self.timeout
        while True:
            try:
                with open(self.recording) as f:
                    lines = f.read().split("\n")
            except OSError:
                lines = []
            complete = lines[1:-1]  # header, rows, and what follows the last newline
            if len(complete) > self.rows:
                self.rows += 1
                return [float(v) for v in complete[self.rows - 1].split(",")]
            if time.monotonic() > end:
                raise RuntimeError("the recorder wrote no row for reading %d within %g s" %
                                   (self.rows, self.timeout))
            time.sleep(0.0005)

    def reading(self, e):
        if self.lockstep:
            self.publish_clock(e["time"])
            time.sleep(self.settle)
        n = self.readings_sent
        self.readings_sent += 1
        sent = time.monotonic()
        self.sensors_pub.publish(array(e["sensors"], "sensors"))
        self.sensor_times.append(sent)
        index = self.base + n
        if self.lockstep:
            if not self.wait(lambda: len(self.answers) > index, self.timeout):
                return {"command": None, "finished": self.finished}
            received, command = self.answers[index]
            self.latencies.append(received - sent)
            if not any(command) and not self.finished:
                # finished is published just before the zero command, on its own connection
                self.wait(lambda: self.finished, 0.02)
            return {"command": command, "finished": self.finished}
        # real time: wait to the end of the period; the command in force is the last received
        seen = self.seen if hasattr(self, "seen") and self.seen >= self.base else self.base
        self.next_tick()
        with self.lock:
            if len(self.answers) > index:
                self.latencies.append(self.answers[index][0] - sent)
            else:
                self.late += 1
            fresh = len(self.answers) > seen
            command = self.answers[-1][1] if fresh else None
            self.seen = len(self.answers)
            finished = self.finished
        return {"command": command, "finished": finished}

    def write_stats(self):
        if not self.stats_path:
            return
        t = self.sensor_times
        rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else None
        gaps = [b - a for a, b in zip(t, t[1:])]
        stats = {
            "middleware": "ros",
            "phase": getattr(self, "phase", None),
            "clock": "lockstep" if getattr(self, "lockstep", True) else "realtime",
            "sensor_messages": len(t),
            "sensor_rate_hz": rate,
            "sensor_period_s": percentiles(gaps),
            "latency_s": percentiles(self.latencies),
            "unanswered_in_period": self.late,
        }
        with open(self.stats_path, "w") as f:
            json.dump(stats, f)
            f.write("\n")


def main():
    argv = rospy.myargv(sys.argv)
    if "--" not in argv or argv.index("--") == len(argv) - 1:
        sys.stderr.write(__doc__)
        return 2
    command = argv[argv.index("--") + 1:]
    rospy.init_node("btr_sim_bridge", disable_signals=True)
    try:
        bridge = Bridge()
        status = bridge.run(command)
    except (ValueError, OSError) as e:
        rospy.logfatal("%s", e)
        return 2
    rospy.signal_shutdown("simulation ended")
    return status


if __name__ == "__main__":
    sys.exit(main())
