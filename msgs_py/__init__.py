"""Topic contracts of the walker graph: names and QoS (topics), the records (records) and their codecs: the
typed walker_interfaces messages (typed), the labelled arrays of older bags (labelled), joint states and
commands (joints), odometry, stamps and the recording tap."""
