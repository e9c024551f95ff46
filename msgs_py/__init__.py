"""Topic contracts of the walker graph: names, QoS, typed records and their common_interfaces codecs."""
