"""Conversions between the core's data and rclpy messages.

- frames: :class:`~fmcw_radar.core.frame.RadarFrame` <-> ``sensor_msgs/Image`` through the
  core codec (docs/raw-frames.md); the header carries the acquisition stamp and frame id;
- configuration: :class:`~fmcw_radar.core.config.RadarConfig` <-> ``std_msgs/String`` (YAML);
- stamps: integer nanoseconds <-> ``builtin_interfaces/Time``;
- point clouds: structured float32 arrays <-> ``sensor_msgs/PointCloud2`` through the core
  field-layout codec (``fmcw_radar.core.pointcloud``).

Byte payloads are handed to rclpy as ``array.array('B')``: the generated message setters accept
that type as is, where a ``bytes`` or list value would be checked element by element in Python.
"""

from __future__ import annotations

import array
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import Header, String

from fmcw_radar.core.config import (
    ConfigError,
    RadarConfig,
    radar_config_from_yaml,
    radar_config_to_yaml,
)
from fmcw_radar.core.frame import RadarFrame, frame_to_image_fields, image_to_samples

#: Largest configuration message accepted (bytes of YAML): a bound on untrusted input.
MAX_CONFIG_MESSAGE_BYTES = 1 << 20
_NS = 1_000_000_000


def ns_to_stamp(stamp_ns: int) -> Time:
    """``builtin_interfaces/Time`` for an integer time in nanoseconds (>= 0)."""
    stamp_ns = int(stamp_ns)
    if stamp_ns < 0:
        raise ValueError(f'stamp {stamp_ns} ns is negative; ROS time starts at 0')
    return Time(sec=stamp_ns // _NS, nanosec=stamp_ns % _NS)


def stamp_to_ns(stamp: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time`` (or anything with sec, nanosec)."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def header(stamp_ns: int, frame_id: str) -> Header:
    """``std_msgs/Header`` with the stamp and frame id."""
    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)


def byte_array(data: np.ndarray | bytes | memoryview) -> array.array:
    """Bytes as ``array.array("B")``: rclpy assigns that to ``uint8[]`` without a Python loop."""
    result = array.array('B')
    if isinstance(data, np.ndarray):
        data = np.ascontiguousarray(data).data
    result.frombytes(data if isinstance(data, bytes) else data.cast('B'))
    return result


def frame_to_image(frame: RadarFrame, frame_id: str, encoding: str | None = None) -> Image:
    """``sensor_msgs/Image`` of one frame (stamp = first chirp's acquisition time).

    Raises
    ------
    FrameError
        If the samples cannot be encoded (wrong shape, ``16SC*`` with non-integer values).
    """
    fields = frame_to_image_fields(frame.samples, encoding)
    message = Image(header=header(frame.stamp_ns, frame_id), height=fields['height'],
                    width=fields['width'], encoding=fields['encoding'],
                    is_bigendian=fields['is_bigendian'], step=fields['step'])
    message.data = byte_array(fields['data'])
    return message


def image_to_frame(message: Image, config: RadarConfig, sequence: int = 0) -> RadarFrame:
    """Decode an Image into a :class:`RadarFrame`, checking it against ``config``.

    Raises
    ------
    FrameError
        When the encoding, dimensions, length or values disagree with ``config``.
    """
    samples = image_to_samples(message, config)
    return RadarFrame(samples=samples, stamp_ns=stamp_to_ns(message.header.stamp),
                      sequence=sequence)


def map_to_image(values: np.ndarray, stamp_ns: int, frame_id: str) -> Image:
    """``sensor_msgs/Image`` ``32FC1`` of a 2D float map (row 0 first, little-endian).

    Used for the range-Doppler map: ``height`` = rows (range bins), ``width`` = columns
    (Doppler bins).
    """
    rows, columns = values.shape
    data = np.ascontiguousarray(values, dtype='<f4')
    message = Image(header=header(stamp_ns, frame_id), height=rows, width=columns,
                    encoding='32FC1', is_bigendian=0, step=columns * 4)
    message.data = byte_array(data.reshape(-1).view(np.uint8))
    return message


def config_to_message(config: RadarConfig) -> String:
    """``std_msgs/String`` holding the configuration as YAML (one ``radar`` section)."""
    return String(data=radar_config_to_yaml(config))


def config_from_message(message: String) -> RadarConfig:
    """Parse a configuration message.

    Raises
    ------
    ConfigError
        On invalid YAML or configuration, or a message over MAX_CONFIG_MESSAGE_BYTES.
    """
    if len(message.data) > MAX_CONFIG_MESSAGE_BYTES:
        raise ConfigError('<config message>', f'{len(message.data)} characters',
                          f'at most {MAX_CONFIG_MESSAGE_BYTES}')
    return radar_config_from_yaml(message.data, source='<config message>')


def points_to_cloud(points: np.ndarray, stamp_ns: int, frame_id: str) -> PointCloud2:
    """``sensor_msgs/PointCloud2`` (height 1) of a structured array, one point per element.

    Parameters
    ----------
    points : structured ndarray, shape (P,)
        Fields of float32 (or other PointField-representable) scalars, e.g. imaging's
        ``POINT_DTYPE``: x, y, z, range, azimuth, elevation, intensity, velocity, snr.
    stamp_ns, frame_id
        Header of the cloud (the frame's acquisition time and sensor frame).
    """
    from fmcw_radar.core.pointcloud import points_to_cloud_fields

    fields = points_to_cloud_fields(points)
    message = PointCloud2(
        header=header(stamp_ns, frame_id), height=fields['height'], width=fields['width'],
        fields=[PointField(name=name, offset=offset, datatype=datatype, count=count)
                for name, offset, datatype, count in fields['fields']],
        is_bigendian=bool(fields['is_bigendian']), point_step=fields['point_step'],
        row_step=fields['row_step'], is_dense=bool(fields['is_dense']))
    message.data = byte_array(np.asarray(fields['data']))
    return message


def cloud_to_points(message: PointCloud2, names: Sequence[str] | None = None) -> np.ndarray:
    """Structured array of a PointCloud2 (shape (height * width,)), without a per-point loop.

    Parameters
    ----------
    message : sensor_msgs/PointCloud2
    names : sequence of str, optional
        Fields to return, in this order (default: all, in message order).

    Raises
    ------
    PointCloudError
        If the layout is inconsistent (the core codec names what disagrees).
    """
    from fmcw_radar.core.pointcloud import cloud_fields_to_points

    return cloud_fields_to_points(
        height=message.height, width=message.width,
        fields=[(f.name, f.offset, f.datatype, f.count) for f in message.fields],
        is_bigendian=message.is_bigendian, point_step=message.point_step,
        row_step=message.row_step, data=np.frombuffer(message.data, dtype=np.uint8),
        names=names)


__all__ = ['MAX_CONFIG_MESSAGE_BYTES', 'byte_array', 'cloud_to_points', 'config_from_message',
           'config_to_message', 'frame_to_image', 'header', 'image_to_frame', 'ns_to_stamp',
           'points_to_cloud', 'stamp_to_ns']
