"""Full radar pipeline on a serial front end: driver_node -> imaging_node + tracking_node.

    ros2 launch fmcw_radar radar_serial.launch.py port:=/dev/ttyACM0 radar_config:=iwr6843_60ghz \
        namespace:=radar_front

The radar configuration (preset name or YAML file) must describe what the front end streams;
the driver publishes it latched on <namespace>/config for the other two nodes. ``rviz:=true``
opens rviz2 on the point cloud (rviz/fmcw_radar.rviz, in <frame_id>, coloured by velocity).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'fmcw_radar'
POSE = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')


def generate_launch_description() -> LaunchDescription:
    config = PathJoinSubstitution([FindPackageShare(PACKAGE), 'config'])
    namespace = LaunchConfiguration('namespace')
    frame_id = LaunchConfiguration('frame_id')
    frames_qos = {'qos.subscriber.reliability': LaunchConfiguration('frames_reliability')}
    arguments = [
        DeclareLaunchArgument('namespace', default_value='radar',
                              description='namespace of the three nodes and their topics'),
        DeclareLaunchArgument('port', default_value='/dev/ttyUSB0',
                              description='serial device of the front end'),
        DeclareLaunchArgument('baud', default_value='921600', description='serial baud rate'),
        DeclareLaunchArgument('radar_config', default_value='iwr6843_60ghz',
                              description='radar preset or YAML file the front end runs'),
        DeclareLaunchArgument('imaging_params',
                              default_value=PathJoinSubstitution([config, 'imaging.yaml']),
                              description='ROS parameters file of imaging_node'),
        DeclareLaunchArgument('tracking_params',
                              default_value=PathJoinSubstitution([config, 'tracking.yaml']),
                              description='ROS parameters file of tracking_node'),
        DeclareLaunchArgument('frames_reliability', default_value='reliable',
                              description='QoS reliability of the frame subscriptions: reliable '
                              '(no frame lost; raw frames over 512 kB are lossy best effort in '
                              'Fast DDS) or best_effort (REP 2003 sensor data)'),
        DeclareLaunchArgument('frame_id', default_value='radar_link',
                              description='TF frame of the radar'),
        DeclareLaunchArgument('frame_encoding', default_value='float32',
                              description='published frame samples: float32, or int16 ADC '
                              'counts (half the bytes; the front end must send int16)'),
        DeclareLaunchArgument('publish_tf', default_value='false',
                              description='publish the static transform base_link -> frame_id'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='start rviz2 with share/fmcw_radar/rviz/fmcw_radar.rviz '
                              '(the point cloud coloured by velocity, in frame_id)'),
        *[DeclareLaunchArgument(axis, default_value='0.0',
                                description=f'radar pose in base_link: {axis} (m or rad)')
          for axis in POSE],
    ]
    driver = Node(package=PACKAGE, executable='driver_node', name='driver_node',
                  namespace=namespace, output='screen',
                  parameters=[{'source': 'serial',
                               'serial.port': LaunchConfiguration('port'),
                               'serial.baud': LaunchConfiguration('baud'),
                               'config_file': LaunchConfiguration('radar_config'),
                               'frame_id': frame_id,
                               'encoding': LaunchConfiguration('frame_encoding')}])
    imaging = Node(package=PACKAGE, executable='imaging_node', name='imaging_node',
                   namespace=namespace, output='screen',
                   parameters=[LaunchConfiguration('imaging_params'), frames_qos])
    tracking = Node(package=PACKAGE, executable='tracking_node', name='tracking_node',
                    namespace=namespace, output='screen',
                    parameters=[LaunchConfiguration('tracking_params'), frames_qos])
    transform = Node(package='tf2_ros', executable='static_transform_publisher',
                     namespace=namespace,
                     condition=IfCondition(LaunchConfiguration('publish_tf')),
                     arguments=['--frame-id', 'base_link', '--child-frame-id', frame_id,
                                *[item for axis in POSE
                                  for item in (f'--{axis}', LaunchConfiguration(axis))]])
    # The RViz file shows /radar/points (the default namespace): remapped to this one.
    rviz = Node(package='rviz2', executable='rviz2', name='rviz2', output='screen',
                condition=IfCondition(LaunchConfiguration('rviz')),
                arguments=['-d', PathJoinSubstitution([FindPackageShare(PACKAGE), 'rviz',
                                                       'fmcw_radar.rviz']), '-f', frame_id],
                remappings=[('/radar/points', ['/', namespace, '/points'])])
    return LaunchDescription([*arguments, driver, imaging, tracking, transform, rviz])
