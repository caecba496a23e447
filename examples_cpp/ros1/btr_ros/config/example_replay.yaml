# btr_node's own parameters (replay.launch loads them after example.yaml).
stop_on_finish: true     # zero command once the replay reports finished
