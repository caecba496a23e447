# Parameters of both nodes (btr_node, replay; btr_record_node, recording) for a
# differential-drive robot set up like the paper's trailer-loading experiment
# (Magnenat & Colas 2021, section 6.2): IMU roll and pitch plus five sectors of
# a front lidar, driven through cmd_vel. Each node's own parameters are in
# example_replay.yaml and example_record.yaml (a node refuses the other's).
# The channel names must match the demo set (config/example_channels.json).

rate: 10.0               # Hz: the recording rate; one replay step per period
step_on_message: false   # true: step on each message of the first input (here the lidar)
sensor_timeout: 0.5      # s: older inputs stop the robot (zero command)

twist_linear: linear     # motor channel <-> cmd_vel linear.x
twist_angular: angular   # motor channel <-> cmd_vel angular.z

adapters:
  # Mean range of each arc (x forward, counter-clockwise positive), clipped at 3 m.
  - type: laser_sectors
    topic: scan
    max_range: 3.0
    sectors:
      - {channel: scan_right,       from: deg(-90), to: deg(-30)}
      - {channel: scan_front_right, from: deg(-30), to: deg(-10)}
      - {channel: scan_front,       from: deg(-10), to: deg(10)}
      - {channel: scan_front_left,  from: deg(10),  to: deg(30)}
      - {channel: scan_left,        from: deg(30),  to: deg(90)}
  # Roll and pitch (rad) of the IMU orientation.
  - type: imu_tilt
    topic: imu/data
    roll: roll
    pitch: pitch
