"""Quality of service per REP 2003, overridable by node parameters.

REP 2003 (sensor data and map QoS): sensor *publishers* offer the system default profile
(reliable, volatile, keep last), sensor *subscribers* ask for the sensor-data profile (best
effort, volatile, keep last 5), so that a best-effort subscriber matches any publisher and a slow
network link never back-pressures the driver. Every policy is stated explicitly: rclpy's
``qos_profile_system_default`` leaves reliability and durability to the middleware, and Fast
DDS's writer default is *transient local*, which would hand the last 10 frames (up to 0.5 s
old) to every late subscriber, a recorder included. ``ros2 topic info -v`` shows these values.
The radar configuration is latched instead: the ``config`` topic is reliable and transient
local with depth 1 on both sides, so a node started late still receives the configuration the
driver published once.

Parameters declared by :func:`declare_qos_parameters` (``<prefix>`` is ``qos``)::

    qos.publisher.reliability   system_default | reliable | best_effort
    qos.publisher.durability    system_default | volatile | transient_local
                                (system_default leaves it to the middleware: transient local
                                in Fast DDS)
    qos.publisher.depth         history depth (0: keep the profile's own)
    qos.subscriber.reliability  ...same, defaults from the sensor-data profile
    qos.subscriber.durability
    qos.subscriber.depth

They are read once at start-up (QoS cannot change on a live endpoint).
"""

from __future__ import annotations

from dataclasses import dataclass

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from fmcw_radar.core.config import ConfigError

RELIABILITY = {
    'system_default': ReliabilityPolicy.SYSTEM_DEFAULT,
    'reliable': ReliabilityPolicy.RELIABLE,
    'best_effort': ReliabilityPolicy.BEST_EFFORT,
}
DURABILITY = {
    'system_default': DurabilityPolicy.SYSTEM_DEFAULT,
    'volatile': DurabilityPolicy.VOLATILE,
    'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
}
#: Largest history depth accepted from a parameter (a bound on memory per endpoint).
MAX_DEPTH = 1000
#: Depth used where a profile leaves the history to the middleware (system default).
DEFAULT_DEPTH = 10

#: REP 2003 sensor publishers: the system default profile with its policies spelled out.
SENSOR_PUBLISHER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEFAULT_DEPTH,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class QosOverrides:
    """Parameter values for one side (publisher or subscriber); empty / 0 keeps the profile's."""

    reliability: str = ''
    durability: str = ''
    depth: int = 0


def publisher_qos(overrides: QosOverrides | None = None) -> QoSProfile:
    """REP 2003 publishers (reliable, volatile, keep last 10), with ``overrides`` applied."""
    return apply_overrides(SENSOR_PUBLISHER_QOS, overrides, 'qos.publisher')


def subscriber_qos(overrides: QosOverrides | None = None) -> QoSProfile:
    """The sensor-data profile (REP 2003 subscribers), with ``overrides`` applied."""
    return apply_overrides(qos_profile_sensor_data, overrides, 'qos.subscriber')


def diagnostics_qos() -> QoSProfile:
    """``/diagnostics``: reliable, volatile, keep last 10 (what diagnostic aggregators ask)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEFAULT_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def config_qos() -> QoSProfile:
    """Latched configuration: reliable, transient local, keep last 1 (both sides)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def apply_overrides(base: QoSProfile, overrides: QosOverrides | None,
                    prefix: str = 'qos') -> QoSProfile:
    """Return a copy of ``base`` with the non-empty ``overrides`` applied.

    Raises
    ------
    ConfigError
        On an unknown policy name or a depth outside 0..MAX_DEPTH.
    """
    depth = base.depth if base.history == HistoryPolicy.KEEP_LAST and base.depth else \
        DEFAULT_DEPTH
    # An explicit keep-last history: a bounded queue whatever the middleware's default.
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=base.reliability, durability=base.durability,
                         liveliness=base.liveliness)
    if overrides is None:
        return profile
    if overrides.reliability:
        if overrides.reliability not in RELIABILITY:
            raise ConfigError(f'{prefix}.reliability', overrides.reliability,
                              'one of ' + ', '.join(RELIABILITY))
        profile.reliability = RELIABILITY[overrides.reliability]
    if overrides.durability:
        if overrides.durability not in DURABILITY:
            raise ConfigError(f'{prefix}.durability', overrides.durability,
                              'one of ' + ', '.join(DURABILITY))
        profile.durability = DURABILITY[overrides.durability]
    if overrides.depth:
        if not 0 < overrides.depth <= MAX_DEPTH:
            raise ConfigError(f'{prefix}.depth', overrides.depth, f'0..{MAX_DEPTH}')
        profile.depth = overrides.depth
    return profile


@dataclass(frozen=True)
class NodeQos:
    """The three profiles a radar node uses."""

    publisher: QoSProfile
    subscriber: QoSProfile
    config: QoSProfile


def declare_qos_parameters(node: Node, prefix: str = 'qos') -> NodeQos:
    """Declare the QoS override parameters on ``node`` and return the resulting profiles.

    Raises
    ------
    ConfigError
        If a parameter names an unknown policy or an out-of-range depth.
    """
    sides = {}
    for side, base_name in (('publisher', 'reliable, volatile, keep last 10 (REP 2003 '
                                          'publishers)'),
                            ('subscriber', 'sensor data (REP 2003 subscribers)')):
        names = {
            'reliability': ('', 'reliability override: ' + ', '.join(RELIABILITY)
                            + f"; empty keeps the {base_name} profile's"),
            'durability': ('', 'durability override: ' + ', '.join(DURABILITY)
                           + f"; empty keeps the {base_name} profile's"),
        }
        values = {}
        for key, (default, doc) in names.items():
            name = f'{prefix}.{side}.{key}'
            values[key] = node.declare_parameter(
                name, default, ParameterDescriptor(description=doc, read_only=True)).value
        depth_name = f'{prefix}.{side}.depth'
        values['depth'] = node.declare_parameter(depth_name, 0, ParameterDescriptor(
            description=f'history depth (keep last); 0 keeps the {base_name} profile\'s',
            read_only=True,
            integer_range=[IntegerRange(from_value=0, to_value=MAX_DEPTH, step=1)])).value
        sides[side] = QosOverrides(**values)
    return NodeQos(publisher=apply_overrides(SENSOR_PUBLISHER_QOS, sides['publisher'],
                                             f'{prefix}.publisher'),
                   subscriber=apply_overrides(qos_profile_sensor_data, sides['subscriber'],
                                              f'{prefix}.subscriber'),
                   config=config_qos())


def describe_qos(profile: QoSProfile) -> str:
    """A one-line description of a profile, for logs and diagnostics."""
    return (f'{profile.reliability.name.lower()}, {profile.durability.name.lower()}, '
            f'{profile.history.name.lower()} {profile.depth}')


__all__ = ['DURABILITY', 'MAX_DEPTH', 'RELIABILITY', 'SENSOR_PUBLISHER_QOS', 'NodeQos',
           'QosOverrides', 'apply_overrides', 'config_qos', 'declare_qos_parameters',
           'describe_qos', 'diagnostics_qos', 'publisher_qos', 'subscriber_qos']
