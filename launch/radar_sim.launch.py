"""Full radar pipeline on the simulator: driver_node -> imaging_node + tracking_node.

    ros2 launch fmcw_radar radar_sim.launch.py namespace:=radar_front \
        scenario:=demo_room_60ghz imaging_params:=/path/imaging.yaml

Every node runs in ``namespace`` (relative topics: <namespace>/frames, /config, /points,
/displacement, ...); launch it twice with two namespaces for two radars. With
``publish_tf:=true`` a static transform base_link -> <frame_id> is published from the ``x y z``
(metres) and ``roll pitch yaw`` (radians) arguments; ``rviz:=true`` opens rviz2 on the point
cloud (rviz/fmcw_radar.rviz, in <frame_id>, coloured by radial velocity).
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'fmcw_radar'
# Beside this file in share/fmcw_radar/launch. A plain path, not a substitution, so that
# `ros2 launch ... --show-args` lists its arguments (imaging_params, publish_tf, ...) too.
PIPELINE = 'pipeline.launch.py'


def generate_launch_description() -> LaunchDescription:
    namespace = LaunchConfiguration('namespace')
    frame_id = LaunchConfiguration('frame_id')
    arguments = [
        DeclareLaunchArgument('namespace', default_value='radar',
                              description='namespace of the three nodes and their topics'),
        DeclareLaunchArgument('scenario', default_value='demo_room_60ghz',
                              description='simulator scenario (name in config/scenarios or file)'),
        DeclareLaunchArgument('frame_id', default_value='radar_link',
                              description='TF frame of the radar'),
    ]
    driver = Node(package=PACKAGE, executable='driver_node', name='driver_node',
                  namespace=namespace, output='screen',
                  parameters=[{'source': 'simulator',
                               'simulator.scenario': LaunchConfiguration('scenario'),
                               'frame_id': frame_id}])
    # imaging_node, tracking_node, the static TF and rviz2, with this file's arguments.
    pipeline = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(os.path.dirname(__file__), PIPELINE)),
        launch_arguments={'namespace': namespace, 'frame_id': frame_id}.items())
    return LaunchDescription([*arguments, driver, pipeline])
