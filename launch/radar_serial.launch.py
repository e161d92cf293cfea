"""Full radar pipeline on a serial front end: driver_node -> imaging_node + tracking_node.

    ros2 launch fmcw_radar radar_serial.launch.py port:=/dev/ttyACM0 radar_config:=iwr6843_60ghz \
        namespace:=radar_front

The radar configuration (preset name or YAML file) must describe what the front end streams;
the driver publishes it latched on <namespace>/config for the other two nodes. ``rviz:=true``
opens rviz2 on the point cloud (rviz/fmcw_radar.rviz, in <frame_id>, coloured by velocity).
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
        DeclareLaunchArgument('port', default_value='/dev/ttyUSB0',
                              description='serial device of the front end'),
        DeclareLaunchArgument('baud', default_value='921600', description='serial baud rate'),
        DeclareLaunchArgument('radar_config', default_value='iwr6843_60ghz',
                              description='radar preset or YAML file the front end runs'),
        DeclareLaunchArgument('frame_id', default_value='radar_link',
                              description='TF frame of the radar'),
        DeclareLaunchArgument('frame_encoding', default_value='float32',
                              description='published frame samples: float32, or int16 ADC '
                              'counts (half the bytes; the front end must send int16)'),
    ]
    driver = Node(package=PACKAGE, executable='driver_node', name='driver_node',
                  namespace=namespace, output='screen',
                  parameters=[{'source': 'serial',
                               'serial.port': LaunchConfiguration('port'),
                               'serial.baud': LaunchConfiguration('baud'),
                               'config_file': LaunchConfiguration('radar_config'),
                               'frame_id': frame_id,
                               'encoding': LaunchConfiguration('frame_encoding')}])
    # imaging_node, tracking_node, the static TF and rviz2, with this file's arguments.
    pipeline = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(os.path.dirname(__file__), PIPELINE)),
        launch_arguments={'namespace': namespace, 'frame_id': frame_id}.items())
    return LaunchDescription([*arguments, driver, pipeline])
