# Parameters of both nodes (btr_node, replay; btr_record_node, recording) for the
# simulated e-puck of sim_robot.launch: its 7 readings on `sensors` (the channels of
# sim_epuck_channels.json, in that order), the scripted teleoperator's wheel speeds on
# `teleop`, btr_node's on `command`.
rate: 10.0               # Hz: the simulator's period
step_on_message: true    # one sample / one replay step per message of sensors
sensor_timeout: 0.5      # s: older inputs stop the robot (zero command)
