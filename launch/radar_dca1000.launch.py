"""Full radar pipeline on a TI radar + DCA1000EVM: driver_node -> imaging_node + tracking_node.

    ros2 launch fmcw_radar radar_dca1000.launch.py cli_port:=/dev/ttyUSB0 \
        cli_config:=iwr6843isk_dca1000 board:=iwr6843isk namespace:=radar_front

The driver sends ``cli_config`` (a .cfg path, or the name of one in share/fmcw_radar/config/
mmwave) to the radar's CLI port, drives the card over UDP (``host_ip`` must be this computer's
address on the card's Ethernet link) and publishes the frames as int16 counts (16SC2) and the
radar configuration derived from the .cfg, latched on <namespace>/config. ``cli_port:=''``
leaves the radar to another tool (mmWave Studio): only the card is driven. Try it without
hardware against ``fmcw-radar emulate --device dca1000 --cfg ... --link /tmp/radar_cli``
(docs/driver.md). ``rviz:=true`` opens rviz2 on the point cloud.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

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
        DeclareLaunchArgument('cli_config', default_value='iwr6843isk_dca1000',
                              description='mmWave .cfg sent to the radar (path, or a name in '
                              'share/fmcw_radar/config/mmwave); also the radar configuration'),
        DeclareLaunchArgument('cli_port', default_value='/dev/ttyUSB0',
                              description="radar CLI port (XDS110 Application/User UART); '' "
                              'when another tool configures the radar'),
        DeclareLaunchArgument('cli_baud', default_value='115200', description='CLI baud rate'),
        DeclareLaunchArgument('host_ip', default_value='192.168.33.30',
                              description="this computer's address on the card's network"),
        DeclareLaunchArgument('fpga_ip', default_value='192.168.33.180',
                              description="the card's address"),
        DeclareLaunchArgument('config_port', default_value='4096',
                              description='UDP command port (host and card)'),
        DeclareLaunchArgument('data_port', default_value='4098', description='UDP data port'),
        DeclareLaunchArgument('publish_incomplete', default_value='false',
                              description='publish frames with missing bytes zero-filled '
                              '(marked on frames_incomplete) instead of dropping them'),
        DeclareLaunchArgument('iq_order', default_value='auto',
                              description="auto (adcbufCfg's sample swap), iq or qi"),
        DeclareLaunchArgument('board', default_value='iwr6843isk',
                              description='antenna layout preset: iwr6843isk, iwr6843aop, '
                              'iwr1843boost, awr1843boost'),
        DeclareLaunchArgument('frame_id', default_value='radar_link',
                              description='TF frame of the radar'),
        DeclareLaunchArgument('frame_encoding', default_value='auto',
                              description='published samples: auto (int16 counts, 16SC2, for '
                              'this source) or float32'),
    ]
    driver = Node(package=PACKAGE, executable='driver_node', name='driver_node',
                  namespace=namespace, output='screen',
                  parameters=[{'source': 'dca1000',
                               'dca1000.cli_config': LaunchConfiguration('cli_config'),
                               'dca1000.cli_port': ParameterValue(
                                   LaunchConfiguration('cli_port'), value_type=str),
                               'dca1000.cli_baud': LaunchConfiguration('cli_baud'),
                               'dca1000.host_ip': LaunchConfiguration('host_ip'),
                               'dca1000.fpga_ip': LaunchConfiguration('fpga_ip'),
                               'dca1000.config_port': LaunchConfiguration('config_port'),
                               'dca1000.data_port': LaunchConfiguration('data_port'),
                               'dca1000.publish_incomplete':
                                   LaunchConfiguration('publish_incomplete'),
                               'dca1000.iq_order': LaunchConfiguration('iq_order'),
                               'dca1000.board': LaunchConfiguration('board'),
                               'frame_id': frame_id,
                               'encoding': LaunchConfiguration('frame_encoding')}])
    # imaging_node, tracking_node, the static TF and rviz2, with this file's arguments.
    pipeline = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(os.path.dirname(__file__), PIPELINE)),
        launch_arguments={'namespace': namespace, 'frame_id': frame_id}.items())
    return LaunchDescription([*arguments, driver, pipeline])
