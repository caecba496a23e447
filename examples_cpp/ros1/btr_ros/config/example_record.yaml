# btr_record_node's own parameters (record.launch loads them after example.yaml).
teleop_input: cmd_vel    # take the teleoperation command from cmd_vel
