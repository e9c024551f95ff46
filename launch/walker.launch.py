"""The walker graph for a full ROS 2 Jazzy install: ``ros2 launch intermittent_walker walker.launch.py``.

The five controller nodes with ``params/robot.yaml``, ``gait.yaml`` and ``swing.yaml`` (what ``walker graph``
starts), and a bridge: ``robot:=sim`` (default) the MuJoCo sim bridge with ``params/sim.yaml`` on sim time,
``robot:=can`` the CAN hardware bridge with ``can_config`` (default ``params/can.yaml``) on wall time.
``params_dir:=DIR`` points at other parameter files; ``target_speed:=0.35`` sets the planner's target;
``viz:=true`` adds the ``viz`` node (``/walker/markers`` for RViz or Foxglove); ``teleop:=true`` the
``teleop`` node (``/joy`` -> the walk's commands behind a deadman: start the joystick driver beside it,
``ros2 run joy game_controller_node``).

Without a full install (``launch`` and ``launch_ros`` are not on PyPI) ``walker graph`` plus
``ros2 run intermittent_walker sim_bridge`` (or ``hardware_bridge``) start the same processes.
Discovery stays on this machine unless the environment says otherwise: set
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (``scripts/env.sh`` does).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from msgs_py.topics import CONTROLLERS
from walker_config import DEFAULT_PARAMS as CONTROLLER_PARAMS
from walker_config import PACKAGE


def _nodes(context):
    robot = LaunchConfiguration("robot").perform(context)
    if robot not in ("sim", "can"):
        raise RuntimeError(f"robot:={robot}: must be sim or can")
    params_dir = LaunchConfiguration("params_dir").perform(context)
    sim_time = robot == "sim"
    common = {"use_sim_time": sim_time, "lockstep": sim_time}  # the sim bridge's default mode is lockstep
    files = [os.path.join(params_dir, name) for name in CONTROLLER_PARAMS]
    speed = LaunchConfiguration("target_speed").perform(context)
    if speed:
        common["target_speed_mps"] = float(speed)
    nodes = [Node(package=PACKAGE, executable=name, name=name, parameters=[*files, common], output="screen")
             for name in CONTROLLERS]
    if robot == "sim":
        nodes.append(Node(package=PACKAGE, executable="sim_bridge", name="sim_bridge", output="screen",
                          parameters=[os.path.join(params_dir, "sim.yaml"), {"use_sim_time": True}]))
    else:
        can_config = (LaunchConfiguration("can_config").perform(context)
                      or os.path.join(params_dir, "can.yaml"))
        nodes.append(Node(package=PACKAGE, executable="hardware_bridge", name="hardware_bridge",
                          output="screen", parameters=[{"can_config": can_config}]))
    if LaunchConfiguration("viz").perform(context).lower() in ("1", "true", "yes"):
        nodes.append(Node(package=PACKAGE, executable="viz", name="viz", output="screen",
                          parameters=[os.path.join(params_dir, "robot.yaml"), {"use_sim_time": sim_time}]))
    if LaunchConfiguration("teleop").perform(context).lower() in ("1", "true", "yes"):
        nodes.append(Node(package=PACKAGE, executable="teleop", name="teleop", output="screen",
                          parameters=[os.path.join(params_dir, "robot.yaml")]))  # wall time, as the joystick
    return nodes


def generate_launch_description():
    share = get_package_share_directory(PACKAGE)
    return LaunchDescription([
        DeclareLaunchArgument("robot", default_value="sim", description="sim (MuJoCo) or can (the robot)"),
        DeclareLaunchArgument("params_dir", default_value=os.path.join(share, "params"),
                              description="folder of robot.yaml, gait.yaml, swing.yaml, sim.yaml, can.yaml"),
        DeclareLaunchArgument("can_config", default_value="", description="robot:=can: the CAN configuration "
                              "(default: params_dir/can.yaml)"),
        DeclareLaunchArgument("target_speed", default_value="", description="the planner's target speed, m/s "
                              "(default: gait.yaml's)"),
        DeclareLaunchArgument("viz", default_value="false", description="true: also draw /walker/markers "
                              "(the viz node)"),
        DeclareLaunchArgument("teleop", default_value="false", description="true: also the teleop node "
                              "(/joy -> /cmd_vel, step length, start, stop, e-stop behind a deadman; run the "
                              "joy package's game_controller_node beside it)"),
        OpaqueFunction(function=_nodes),
    ])
