"""ROS 2 messages without ROS: the rosbags typestore (ROS 2 Jazzy) and message builders.

Messages built here are rosbags dataclasses of the pinned ``Stores.ROS2_JAZZY`` typestore; their
CDR bytes are what rclpy publishes and what ``ros2 bag`` records, so bags move between this
package, rclpy (``publish(bytes)``, ``raw=True`` subscriptions) and ``ros2 bag`` unchanged.

The raw-frame layout (docs/raw-frames.md) is the ``fmcw_radar.core.frame`` codec; this module adds
the header and the message classes around it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import numpy as np
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__Image as Image
from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__PointCloud2 as PointCloud2
from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__PointField as PointField
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64MultiArray as Float64MultiArray
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
from rosbags.typesys.stores.ros2_jazzy import (
    std_msgs__msg__MultiArrayDimension as MultiArrayDimension,
)
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayLayout as MultiArrayLayout
from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

from fmcw_radar.core.config import RadarConfig, radar_config_from_yaml, radar_config_to_yaml
from fmcw_radar.core.frame import FrameError, RadarFrame, frame_to_image_fields, image_to_samples
from fmcw_radar.core.pointcloud import cloud_fields_to_points, points_to_cloud_fields

#: The one typestore of the package: message definitions and hashes of ROS 2 Jazzy. Its
#: message classes are those of ``rosbags.typesys.stores.ros2_jazzy`` (typed dataclasses).
typestore = get_typestore(Stores.ROS2_JAZZY)

IMAGE = 'sensor_msgs/msg/Image'
POINTCLOUD2 = 'sensor_msgs/msg/PointCloud2'
STRING = 'std_msgs/msg/String'
FLOAT64_MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'
HEADER = 'std_msgs/msg/Header'

#: Default TF frame of the radar (no leading slash, REP 105 style).
DEFAULT_FRAME_ID = 'radar_link'

#: Largest serialized message accepted from a bag or the wire (bytes): a largest frame
#: (MAX_FRAME_VALUES complex float32 values = 32 MiB) plus headroom for header and strings.
MAX_MESSAGE_BYTES = (1 << 25) + (1 << 20)

_types = typestore.types

M = TypeVar('M')


class MessageError(ValueError):
    """Bytes that do not decode as the named message type, or a message too large."""


# ---- serialization -------------------------------------------------------------------------
def serialize(message: object, msgtype: str | None = None) -> bytes:
    """CDR bytes (little-endian, with the 4-byte encapsulation header) of a message.

    ``msgtype`` defaults to the message's own ``__msgtype__``.

    Raises
    ------
    MessageError
        Not a message of the typestore, or one that does not serialize as ``msgtype``.
    """
    name = msgtype or getattr(message, '__msgtype__', None)
    if not isinstance(name, str) or name not in _types:
        raise MessageError(f'{type(message).__name__} is not a message of a known type')
    return bytes(typestore.serialize_cdr(message, name))


def expect(message: object, cls: type[M]) -> M:
    """``message``, checked to be a ``cls`` (a message class of :data:`typestore`).

    Raises
    ------
    MessageError
        A message of another type.
    """
    if not isinstance(message, cls):
        raise MessageError(f'{getattr(type(message), "__msgtype__", type(message).__name__)} '
                           f'where {getattr(cls, "__msgtype__", cls.__name__)} was expected')
    return message


def deserialize(data: bytes | memoryview, msgtype: str) -> object:
    """Decode CDR bytes into a rosbags message of type ``msgtype``.

    Raises
    ------
    MessageError
        Unknown type, more than ``MAX_MESSAGE_BYTES``, or bytes that are not a valid message
        (truncated, bad lengths, bad encapsulation).
    """
    if msgtype not in _types:
        raise MessageError(f'unknown message type {msgtype!r}')
    if len(data) > MAX_MESSAGE_BYTES:
        raise MessageError(f'{msgtype} of {len(data)} bytes exceeds the limit of '
                           f'{MAX_MESSAGE_BYTES} bytes')
    if len(data) < 4 or bytes(data[:2]) not in (b'\x00\x00', b'\x00\x01'):
        raise MessageError(f'{msgtype}: not CDR (bad encapsulation header)')
    try:
        return typestore.deserialize_cdr(data, msgtype)
    except Exception as error:  # any decoding failure is corrupt input
        raise MessageError(f'{msgtype} does not decode: {type(error).__name__}: {error}') \
            from None


# ---- stamps and headers --------------------------------------------------------------------
def stamp(stamp_ns: int) -> Time:
    """``builtin_interfaces/Time`` for a time in nanoseconds (>= 0)."""
    stamp_ns = int(stamp_ns)
    if stamp_ns < 0:
        raise ValueError(f'stamp {stamp_ns} ns is negative')
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(time: Time) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return int(time.sec) * 1_000_000_000 + int(time.nanosec)


def header(stamp_ns: int, frame_id: str = DEFAULT_FRAME_ID) -> Header:
    """``std_msgs/Header`` with the given stamp (ns) and frame id."""
    return Header(stamp=stamp(stamp_ns), frame_id=frame_id)


# ---- raw frames ----------------------------------------------------------------------------
def image_message(frame: RadarFrame, frame_id: str = DEFAULT_FRAME_ID,
                  encoding: str | None = None) -> Image:
    """``sensor_msgs/Image`` holding one frame (layout of docs/raw-frames.md).

    Parameters
    ----------
    frame : RadarFrame
        Samples (chirps, channels, samples); ``header.stamp`` is ``frame.stamp_ns``.
    frame_id : str
        TF frame of the radar.
    encoding : str, optional
        ``32FC2`` / ``32FC1`` by sample kind, or ``16SC2`` / ``16SC1`` for whole ADC counts.
    """
    fields = frame_to_image_fields(frame.samples, encoding)
    return Image(header=header(frame.stamp_ns, frame_id), **fields)


def frame_from_image(message: Image, config: RadarConfig, sequence: int = 0) -> RadarFrame:
    """Decode an Image message into a RadarFrame checked against ``config``.

    ``sequence`` is the caller's count (Image carries no frame counter).

    Raises
    ------
    FrameError
        Encoding, dimensions, step, length, byte order or values disagree with ``config``.
    """
    samples = image_to_samples(message, config)
    return RadarFrame(samples=samples, stamp_ns=stamp_ns(message.header.stamp),
                      sequence=sequence)


# ---- configuration -------------------------------------------------------------------------
def string_message(text: str) -> String:
    """``std_msgs/String``."""
    return String(data=text)


def config_message(config: RadarConfig) -> String:
    """``std_msgs/String`` holding the configuration's YAML (the ``config`` topic)."""
    return String(data=radar_config_to_yaml(config))


def config_from_message(message: String, source: str = '<config message>') -> RadarConfig:
    """Parse a ``config`` String message (raises ConfigError)."""
    return radar_config_from_yaml(message.data, source)


# ---- point clouds --------------------------------------------------------------------------
def pointcloud_message(points: np.ndarray, stamp_ns: int,
                       frame_id: str = DEFAULT_FRAME_ID) -> PointCloud2:
    """``sensor_msgs/PointCloud2`` of a structured array of points (one field per dtype field)."""
    fields = points_to_cloud_fields(points)
    point_fields = [PointField(name=name, offset=offset, datatype=datatype, count=count)
                    for name, offset, datatype, count in fields['fields']]
    return PointCloud2(header=header(stamp_ns, frame_id), height=fields['height'],
                       width=fields['width'], fields=point_fields,
                       is_bigendian=fields['is_bigendian'], point_step=fields['point_step'],
                       row_step=fields['row_step'], data=fields['data'],
                       is_dense=fields['is_dense'])


def points_from_cloud(message: PointCloud2, names: list[str] | None = None) -> np.ndarray:
    """Structured array (packed, native) of a PointCloud2 message's points (PointCloudError)."""
    return cloud_fields_to_points(height=message.height, width=message.width,
                                  fields=message.fields, is_bigendian=message.is_bigendian,
                                  point_step=message.point_step, row_step=message.row_step,
                                  data=message.data, names=names)


# ---- arrays --------------------------------------------------------------------------------
def float64_array_message(values: np.ndarray, labels: tuple[str, ...] | None = None
                          ) -> Float64MultiArray:
    """``std_msgs/Float64MultiArray`` of an n-d array (row-major, dims labelled).

    ``layout.dim[i]`` has ``size = shape[i]`` and ``stride = prod(shape[i:])`` as the message
    documentation defines; ``data_offset`` is 0.
    """
    values = np.ascontiguousarray(values, dtype=np.float64)
    labels = labels or tuple(f'dim{i}' for i in range(values.ndim))
    if len(labels) != values.ndim:
        raise ValueError(f'{len(labels)} labels for a {values.ndim}-d array')
    strides: Sequence[int] = np.cumprod(values.shape[::-1])[::-1].tolist() if values.ndim else []
    dims = [MultiArrayDimension(label=label, size=int(size), stride=int(stride))
            for label, size, stride in zip(labels, values.shape, strides, strict=True)]
    return Float64MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0),
                             data=values.reshape(-1))


def array_from_float64_message(message: Float64MultiArray) -> np.ndarray:
    """The n-d array of a Float64MultiArray (shape from ``layout.dim``), checked against data."""
    shape = tuple(int(dim.size) for dim in message.layout.dim)
    offset = int(message.layout.data_offset)
    data = np.asarray(message.data, dtype=np.float64)
    count = int(np.prod(shape)) if shape else data.size - offset
    if offset < 0 or offset + count > data.size:
        raise MessageError(f'Float64MultiArray layout {shape} (offset {offset}) needs '
                           f'{offset + count} values, data holds {data.size}')
    return data[offset:offset + count].reshape(shape) if shape else data[offset:]


__all__ = [
    'DEFAULT_FRAME_ID', 'FLOAT64_MULTI_ARRAY', 'HEADER', 'IMAGE', 'MAX_MESSAGE_BYTES',
    'POINTCLOUD2', 'STRING', 'FrameError', 'MessageError', 'array_from_float64_message',
    'config_from_message', 'config_message', 'deserialize', 'expect', 'float64_array_message',
    'frame_from_image', 'header', 'image_message', 'pointcloud_message', 'points_from_cloud',
    'serialize', 'stamp', 'stamp_ns', 'string_message', 'typestore',
]
