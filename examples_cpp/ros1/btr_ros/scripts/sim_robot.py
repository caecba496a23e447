#!/usr/bin/env python3
"""The simulated e-puck standing in for a robot and its joystick (sim_robot.launch).

It puts the robot of `btr-sim` on the topics of a robot, in real time (10 Hz on
the wall clock), and waits for requests:

  ~drive  std_srvs/Trigger  the scripted teleoperator drives the next of ~demos
                            demonstrations of ~task: `teleop` then `sensors` every
                            period, as a joystick and the robot's drivers would.
                            Returns once it is driven; a recorder started with
                            /btr_record/start before the call records it.
  ~trial  std_srvs/Trigger  the next of ~trials replays: calls ~replayer/reset,
                            publishes `sensors`, drives with btr_node's `command`
                            until `finished` or the time limit, and says how the
                            trial ended. After the last one, the outcomes of all
                            and ~out/traces-TASK.png.

Topics: sensors, teleop (published), command, finished (subscribed), as
sim_bridge.py. Between requests the robot stands still and publishes nothing.
The world, the noise and the scripted teleoperator are those of `btr-sim eval`
(the demonstrations of ~record_seed, the trials of ~seed).

Parameters: ~btr_sim (the executable), ~task, ~demos, ~trials, ~seed,
~record_seed, ~out, ~replayer, and the bridge's ~timeout and ~settle.
"""
import json
import os
import shutil
import subprocess
import sys
import threading
import time

import rospy
from std_srvs.srv import Trigger, TriggerResponse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sim_bridge  # noqa: E402

KNOWN = {"btr_sim", "task", "demos", "trials", "seed", "record_seed", "out", "replayer", "timeout", "settle"}

# How each outcome of `btr-sim` ends a trial, for the one who asked for it.
ENDINGS = {
    "success": "success: the task achieved without touching a wall",
    "collision": "collision: the robot touched a wall",
    "wrong_room": "wrong room: it ended in the room of the other colour",
    "not_in_front": "not in front: it turned outside the zone in front of the poster",
    "not_looking": "not looking: in front of the poster, the camera off it",
    "stopped": "stopped: it ended short of the target",
}

class Session:
    """One `btr-sim robot record|replay` process, read one event at a time: the
    simulator waits for the answer to each event, so a held event pauses the world."""

    def __init__(self, command):
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.held = None  # the event that ended the last request, answered by the next one

    def release(self):
        """Answers the held event: the world goes on."""
        if self.held is not None:
            self.held = None
            self.answer({"ok": True})

    def next(self):
        line = self.process.stdout.readline()
        if not line:
            status = self.process.wait()
            raise RuntimeError("the simulator ended (exit status %d) without finishing its session" % status)
        return json.loads(line)

    def answer(self, answer):
        self.process.stdin.write(json.dumps(answer) + "\n")
        self.process.stdin.flush()

    def finish(self):
        """Answers the last event and waits for the simulator's exit status."""
        self.process.stdin.close()
        return self.process.wait()

    def close(self):
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()


class StandIn(sim_bridge.Bridge):
    def __init__(self):
        super().__init__(KNOWN)
        self.btr_sim = rospy.get_param("~btr_sim", "btr-sim")
        self.task = rospy.get_param("~task", "go-to-room")
        self.demos = int(rospy.get_param("~demos", 4))
        self.trials = int(rospy.get_param("~trials", 4))
        self.seed = int(rospy.get_param("~seed", 2))
        self.record_seed = int(rospy.get_param("~record_seed", 1))
        self.out = os.path.abspath(os.path.expanduser(rospy.get_param("~out", "~/btr-sim/ros-robot")))
        if shutil.which(self.btr_sim) is None:
            raise ValueError("~btr_sim: no executable %r (build it with cargo build --release -p btr-sim "
                             "and pass btr_sim:=$PWD/target/release/btr-sim)" % self.btr_sim)
        if self.demos < 1 or self.trials < 1:
            raise ValueError("~demos and ~trials must be at least 1")
        os.makedirs(self.out, exist_ok=True)
        self.summary_path = os.path.join(self.out, "summary.json")
        self.traces = os.path.join(self.out, "traces-%s.png" % self.task)
        self.record_command = [self.btr_sim, "robot", "record"] + self.common(self.demos)
        self.busy = threading.Lock()
        self.recording = None  # the record session, None before the first drive or once closed
        self.replaying = None
        self.driven = 0        # demonstrations driven, over the node's life
        self.tried = 0
        rospy.Service("~drive", Trigger, lambda _: self.serve(self.drive))
        rospy.Service("~trial", Trigger, lambda _: self.serve(self.trial))
        rospy.loginfo("the simulated e-puck (%s) is ready: %d demonstrations to drive (~drive), then %d trials "
                      "(~trial); it writes to %s", self.task, self.demos, self.trials, self.out)

    def common(self, demos):
        return ["--task", self.task, "--record-seed", str(self.record_seed), "--demos", str(demos),
                "--clock", "realtime"]

    def replay_command(self):
        # the demonstrations driven so far (the first of those chosen for ~demos are those chosen
        # for fewer), or all ~demos when this node drove none: they give the trials' time limit
        return [self.btr_sim, "robot", "replay"] + self.common(self.driven or self.demos) + [
            "--trials", str(self.trials), "--seed", str(self.seed), "-o", self.summary_path,
            "--traces", self.traces]

    def serve(self, request):
        if not self.busy.acquire(blocking=False):
            return TriggerResponse(success=False, message="busy with the previous request")
        try:
            message = request()
            rospy.loginfo("%s", message)
            return TriggerResponse(success=True, message=message)
        except Exception as e:  # the answer says what went wrong; the robot stands and waits
            rospy.logerr("%s", e)
            return TriggerResponse(success=False, message=str(e))
        finally:
            self.busy.release()

    # ---- recording ----------------------------------------------------------

    def drive(self):
        if self.replaying is not None or self.tried:
            raise RuntimeError("the trials have begun: restart sim_robot.launch to drive demonstrations again")
        if self.driven == self.demos:
            raise RuntimeError("all %d demonstrations are driven (demos:=%d); replay them, or restart "
                               "sim_robot.launch with more" % (self.demos, self.demos))
        self.wait_for_listeners([self.sensors_pub, self.teleop_pub], "the recorder (record.launch)")
        if self.recording is None:
            self.recording = Session(self.record_command)
            hello = self.recording.next()
            self.lockstep, self.period, self.phase = False, hello["period"], "record"
            self.recording.answer({"ok": True})
        session = self.recording
        try:
            session.release()
            start = session.next()
            if start["event"] != "demo_start":
                raise RuntimeError("the simulator sent %s instead of a demonstration" % start["event"])
            session.answer({"ok": True})
            self.tick = time.monotonic()
            began = self.tick
            while True:
                event = session.next()
                if event["event"] == "demo_end":
                    break
                self.sample(event)
                session.answer({"ok": True})
            self.driven += 1
            message = "demonstration %d of %d driven (%s): %d periods, %.1f s" % (
                self.driven, self.demos, start["label"], event["samples"], time.monotonic() - began)
            if self.driven == self.demos:
                session.answer({"ok": True})
                end = session.next()
                session.answer({"ok": True})
                if end["event"] != "end" or session.finish() != 0:
                    raise RuntimeError("the simulator did not end its recording session cleanly")
                self.recording = None
                message += "; that was the last one: call /btr_record/stop, then replay"
            else:
                session.held = event  # answered by the next ~drive: the world waits
                message += "; call /btr_record/stop now"
            return message
        except Exception as e:
            session.close()
            self.recording = None
            self.driven = 0
            raise RuntimeError("%s; the next ~drive starts again from the first demonstration" % e)

    # ---- replay ---------------------------------------------------------------

    def trial(self):
        if self.recording is not None:  # demonstrations left undriven: the replay uses those driven
            self.recording.close()
            self.recording = None
        if self.tried == self.trials:
            raise RuntimeError("all %d trials are run (trials:=%d); the outcomes are in %s" %
                               (self.trials, self.trials, self.summary_path))
        self.wait_for_listeners([self.sensors_pub], "btr_node (replay.launch)")
        new = self.replaying is None
        if new:
            self.replaying = Session(self.replay_command())
        session = self.replaying
        try:
            if new:
                self.handle(session.next())  # hello: waits for btr_node's reset service and command
                session.answer({"ok": True})
            session.release()
            start = session.next()
            if start["event"] != "trial_start":
                raise RuntimeError("the simulator sent %s instead of a trial" % start["event"])
            self.handle(start)  # resets btr_node
            session.answer({"ok": True})
            while True:
                event = session.next()
                if event["event"] == "trial_end":
                    break
                session.answer(self.reading(event))
            self.tried += 1
            ending = ENDINGS.get(event["outcome"], event["outcome"])
            message = "trial %d of %d (%s): %s, after %.1f s%s" % (
                self.tried, self.trials, start["label"], ending, event["steps"] * self.period,
                " (btr_node reported finished)" if event["finished"] else " (the time limit)")
            if event["missed"] == event["steps"]:
                message += "; no command came on command during the trial: is btr_node running?"
            if self.tried < self.trials:
                session.held = event
                return message
            session.answer({"ok": True})
            end = session.next()
            session.answer({"ok": True})
            if end["event"] != "end" or session.finish() != 0:
                raise RuntimeError("the simulator did not end its replay session cleanly")
            self.replaying = None
            return message + "\n" + self.outcomes()
        except Exception as e:
            session.close()
            self.replaying = None
            self.tried = 0
            raise RuntimeError("%s; the next ~trial starts again from the first trial" % e)

    def wait_for_listeners(self, publishers, who, seconds=10.0):
        end = time.monotonic() + seconds
        while not all(p.get_num_connections() > 0 for p in publishers):
            if time.monotonic() > end or rospy.is_shutdown():
                raise RuntimeError("nothing subscribes to %s: start %s first" %
                                   (" and ".join(p.resolved_name for p in publishers), who))
            time.sleep(0.05)

    def outcomes(self):
        summary = json.load(open(self.summary_path))
        counts = ", ".join("%s %d" % kv for kv in summary["counts"].items() if kv[1])
        text = "%d trials with %d demonstrations: %s" % (summary["trials"], summary["demos"], counts)
        text += sim_bridge.in_context(self.task, summary["demos"])
        return text + "; traces: " + self.traces

    def shutdown(self):
        for session in (self.recording, self.replaying):
            if session is not None:
                session.close()


def main():
    rospy.init_node("sim_robot")
    try:
        robot = StandIn()
    except (ValueError, KeyError) as e:
        rospy.logfatal("%s", e)
        return 2
    rospy.on_shutdown(robot.shutdown)
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
