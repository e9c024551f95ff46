"""The shared ROS 2 plumbing of every walker process: the node base (walker_ros.node), the runtime
(walker_ros.runtime: executor, Ctrl-C, ``run_node``), the in-process bus of a composed graph
(walker_ros.intra), the real-time options (walker_ros.realtime), the lockstep gate (walker_ros.lockstep),
the base both bridges extend (walker_ros.bridge) and the one way to start and stop child processes
(walker_ros.processes)."""
