"""Plant, controller and recorder: the same graph `crane-sim run` starts.

    ros2 launch crane_sim leveling.launch.py scenario:=/path/to/paper.yaml \
        leveling:=true mode:=lockstep bag:=out/run1

Arguments: scenario (required), mode (lockstep|realtime), leveling (true|false),
law (paper|pid|none), bag (output bag directory; empty: no recorder), h_g, stroke_limit,
rate_limit, ts (controller; defaults match config/vehicles/ns1600a.yaml).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def generate_launch_description():
    args = {
        "scenario": ("", "scenario YAML file"),
        "mode": ("lockstep", "lockstep or realtime"),
        "leveling": ("true", "leveling on (true) or locked (false)"),
        "law": ("paper", "paper, pid or none"),
        "bag": ("", "bag directory to record to (empty: no recorder)"),
        "ts": ("0.04", "sampling period (s)"),
        "h_g": ("1.0", "cylinder lever arm h_g (m), eq. (74)"),
        "stroke_limit": ("0.15", "max |retraction| (m)"),
        "rate_limit": ("0.05", "max |retraction rate| (m/s)"),
    }
    declared = [DeclareLaunchArgument(k, default_value=v, description=d) for k, (v, d) in args.items()]
    cfg = {k: LaunchConfiguration(k) for k in args}
    record = PythonExpression(["'", cfg["bag"], "' != ''"])
    recorder = Node(package="crane_sim", executable="recorder", name="recorder", output="screen",
                    parameters=[{"output": cfg["bag"], "use_sim_time": True}],
                    condition=IfCondition(record))
    controller = Node(package="crane_leveling", executable="controller", name="controller",
                      output="screen",
                      parameters=[{"ts": cfg["ts"], "h_g": cfg["h_g"],
                                   "stroke_limit": cfg["stroke_limit"],
                                   "rate_limit": cfg["rate_limit"],
                                   "leveling_enabled": cfg["leveling"], "law": cfg["law"],
                                   "use_sim_time": True}])
    plant = Node(package="crane_sim", executable="plant", name="plant", output="screen",
                 parameters=[{"scenario": cfg["scenario"], "mode": cfg["mode"],
                              "wait_subscribers": PythonExpression(["2 if ", record, " else 1"])}])
    # The run ends when the plant reaches the end of the track: stop the others (the
    # recorder closes its bag on shutdown).
    stop_all = RegisterEventHandler(OnProcessExit(target_action=plant,
                                                  on_exit=[EmitEvent(event=Shutdown())]))
    return LaunchDescription([*declared, recorder, controller, plant, stop_all])
