"""``sensor_msgs/PointCloud2`` field layout codec: structured numpy arrays <-> cloud fields.

A point cloud is a structured array, one record per point (e.g. the imaging pipeline's
``POINT_DTYPE``: float32 ``x, y, z, range, azimuth, elevation, intensity, velocity, snr``).
Its PointCloud2 form is the field list ``(name, offset, datatype, count)``, ``point_step``,
``row_step`` and the bytes. Both directions are whole-array numpy views and copies: no Python
loop over points.

Writing always produces little-endian, unorganised clouds (``height = 1``) whose fields keep the
array's offsets (so a dtype with padding, such as TI's 32-byte ``x, y, z, intensity, velocity``
layout, is written as is). Reading accepts any valid layout: padding between fields and at the
end of a point (``point_step`` larger than the fields need), padded rows (``row_step`` larger
than ``width * point_step``), organised clouds (``height > 1``, flattened row-major) and
big-endian data; it validates every offset and length against the byte count before viewing it.
"""

from __future__ import annotations

import array
from collections.abc import Iterable, Sequence
from typing import Literal, Protocol, TypedDict

import numpy as np

#: PointField datatype codes (sensor_msgs/msg/PointField) -> little-endian numpy dtype.
POINTFIELD_DTYPES: dict[int, np.dtype] = {
    1: np.dtype('<i1'),  # INT8
    2: np.dtype('<u1'),  # UINT8
    3: np.dtype('<i2'),  # INT16
    4: np.dtype('<u2'),  # UINT16
    5: np.dtype('<i4'),  # INT32
    6: np.dtype('<u4'),  # UINT32
    7: np.dtype('<f4'),  # FLOAT32
    8: np.dtype('<f8'),  # FLOAT64
}
INT8, UINT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 = range(1, 9)

#: Largest cloud accepted from a message (points) and largest count of one field.
MAX_CLOUD_POINTS = 1 << 22
MAX_CLOUD_BYTES = 1 << 28
MAX_FIELD_COUNT = 1 << 10
MAX_FIELDS = 256

FieldTuple = tuple[str, int, int, int]


class PointFieldLike(Protocol):
    """A ``sensor_msgs/PointField`` (rosbags or rclpy)."""

    @property
    def name(self) -> str: ...

    @property
    def offset(self) -> int: ...

    @property
    def datatype(self) -> int: ...

    @property
    def count(self) -> int: ...


class CloudFields(TypedDict):
    """The ``sensor_msgs/PointCloud2`` fields of a point array, but the header."""

    height: int
    width: int
    fields: list[FieldTuple]
    is_bigendian: bool
    point_step: int
    row_step: int
    data: np.ndarray
    is_dense: bool


class PointCloudError(ValueError):
    """A PointCloud2 layout that is inconsistent, out of bounds or not representable."""


def _datatype_of(dtype: np.dtype, name: str) -> int:
    base = dtype.newbyteorder('<') if dtype.byteorder == '>' else dtype
    for code, candidate in POINTFIELD_DTYPES.items():
        if base == candidate or base == candidate.newbyteorder('='):
            return code
    raise PointCloudError(f'field {name!r} has dtype {dtype}, which PointField cannot hold '
                          '(int8/16/32, uint8/16/32, float32, float64)')


def cloud_fields_of(dtype: np.dtype) -> list[FieldTuple]:
    """The PointField list ``(name, offset, datatype, count)`` for a structured dtype.

    Sub-array fields (``('normal', '<f4', (3,))``) become one PointField with ``count = 3``.
    """
    layout = dtype.fields
    if dtype.names is None or layout is None:
        raise PointCloudError(f'points must be a structured array, got dtype {dtype}')
    fields = []
    for name in dtype.names:
        field_dtype, offset = layout[name][:2]
        count = 1
        if field_dtype.subdtype is not None:
            field_dtype, shape = field_dtype.subdtype
            count = int(np.prod(shape))
        fields.append((name, int(offset), _datatype_of(field_dtype, name), count))
    return fields


def points_to_cloud_fields(points: np.ndarray) -> CloudFields:
    """PointCloud2 fields (all but the header) for a structured array of points.

    Parameters
    ----------
    points : ndarray, shape (n,)
        Structured array; every field of a PointField datatype (scalar or fixed sub-array).

    Returns
    -------
    dict
        ``height`` (1), ``width`` (n), ``fields`` (list of ``(name, offset, datatype, count)``),
        ``is_bigendian`` (False), ``point_step`` (the dtype's itemsize), ``row_step``
        (``n * point_step``), ``data`` (uint8 ndarray of ``row_step`` bytes) and ``is_dense``
        (True when no floating-point field holds NaN or Inf, REP 117).
    """
    points = np.asarray(points)
    fields = cloud_fields_of(points.dtype)
    if points.ndim != 1:
        points = points.reshape(-1)
    if points.size > MAX_CLOUD_POINTS:
        raise PointCloudError(f'{points.size} points, at most {MAX_CLOUD_POINTS} accepted')
    little = points.dtype.newbyteorder('<')
    packed = np.ascontiguousarray(points.astype(little, copy=False))
    dense = True
    for name in points.dtype.names or ():
        values = packed[name]
        if values.dtype.kind == 'f' and values.size and not np.all(np.isfinite(values)):
            dense = False
            break
    point_step = points.dtype.itemsize
    return {'height': 1, 'width': int(points.size), 'fields': fields, 'is_bigendian': False,
            'point_step': point_step, 'row_step': point_step * int(points.size),
            'data': packed.view(np.uint8).reshape(-1), 'is_dense': dense}


def _field_tuple(field: FieldTuple | PointFieldLike) -> FieldTuple:
    if isinstance(field, tuple | list):
        name, offset, datatype, count = field
    else:
        name, offset, datatype, count = field.name, field.offset, field.datatype, field.count
    return str(name), int(offset), int(datatype), int(count)


def layout_dtype(fields: Iterable[FieldTuple | PointFieldLike], point_step: int,
                 is_bigendian: bool = False, names: Sequence[str] | None = None) -> np.dtype:
    """The structured dtype that views one point of a cloud (padding included).

    Raises
    ------
    PointCloudError
        Unknown datatype, bad count, a field beyond ``point_step``, overlapping or duplicate
        fields, or a requested name the cloud lacks.
    """
    parsed = [_field_tuple(field) for field in fields]
    if len(parsed) > MAX_FIELDS:
        raise PointCloudError(f'{len(parsed)} fields, at most {MAX_FIELDS} accepted')
    if point_step <= 0 or point_step > MAX_CLOUD_BYTES:
        raise PointCloudError(f'point_step {point_step} out of range')
    order: Literal['<', '>'] = '>' if is_bigendian else '<'
    formats, offsets, spans, seen = [], [], [], set()
    for name, offset, datatype, count in parsed:
        if datatype not in POINTFIELD_DTYPES:
            raise PointCloudError(f'field {name!r}: datatype {datatype} is not one of 1..8 '
                                  '(INT8 .. FLOAT64)')
        if not 1 <= count <= MAX_FIELD_COUNT:
            raise PointCloudError(f'field {name!r}: count {count} not in 1..{MAX_FIELD_COUNT}')
        if name in seen or not name:
            raise PointCloudError(f'field name {name!r} is empty or repeated')
        seen.add(name)
        dtype = POINTFIELD_DTYPES[datatype].newbyteorder(order)
        end = offset + dtype.itemsize * count
        if offset < 0 or end > point_step:
            raise PointCloudError(f'field {name!r} spans bytes {offset}..{end}, beyond '
                                  f'point_step {point_step}')
        formats.append(dtype if count == 1 else (dtype, (count,)))
        offsets.append(offset)
        spans.append((offset, end, name))
    spans.sort()
    for (_, end, first), (start, _, second) in zip(spans, spans[1:], strict=False):
        if start < end:
            raise PointCloudError(f'fields {first!r} and {second!r} overlap')
    field_names = [field[0] for field in parsed]
    if names is not None:
        missing = [name for name in names if name not in seen]
        if missing:
            raise PointCloudError(f'cloud lacks fields {missing}; it has {field_names}')
    return np.dtype({'names': field_names, 'formats': formats, 'offsets': offsets,
                     'itemsize': point_step})


def cloud_fields_to_points(*, height: int, width: int,
                           fields: Iterable[FieldTuple | PointFieldLike], is_bigendian: bool,
                           point_step: int, row_step: int, data: object,
                           names: Sequence[str] | None = None, **_ignored: object
                           ) -> np.ndarray:
    """Decode PointCloud2 fields into a packed, native-endian structured array.

    Parameters
    ----------
    height, width, fields, is_bigendian, point_step, row_step, data
        The PointCloud2 fields (``fields`` as ``(name, offset, datatype, count)`` tuples or
        PointField objects; ``data`` as bytes, memoryview or uint8 ndarray). Other keys
        (``is_dense``, ``header``) are ignored, so ``**points_to_cloud_fields(...)`` works.
    names : sequence of str, optional
        Fields to return, in this order (all fields, in message order, by default).

    Returns
    -------
    ndarray, shape (height * width,)
        Packed structured array (no padding) with the requested fields.

    Raises
    ------
    PointCloudError
        A layout that does not fit the data, out-of-bounds sizes, or unknown datatypes.
    """
    height, width, point_step, row_step = int(height), int(width), int(point_step), int(row_step)
    if height < 0 or width < 0 or height * width > MAX_CLOUD_POINTS:
        raise PointCloudError(f'cloud of {height} x {width} points; at most '
                              f'{MAX_CLOUD_POINTS} points accepted')
    view_dtype = layout_dtype(fields, point_step, bool(is_bigendian), names)
    if row_step < width * point_step:
        raise PointCloudError(f'row_step {row_step} < width * point_step = '
                              f'{width * point_step}')
    if isinstance(data, np.ndarray):
        raw = data
    elif isinstance(data, bytes | bytearray | memoryview | array.array):
        raw = np.frombuffer(memoryview(data).cast('B'), dtype=np.uint8)
    else:
        raise PointCloudError(f'data of type {type(data).__name__} is not a byte buffer')
    raw = raw.reshape(-1)
    if raw.dtype != np.uint8:
        raw = raw.view(np.uint8)
    needed = row_step * (height - 1) + width * point_step if height and width else 0
    if raw.size < needed:
        raise PointCloudError(f'data holds {raw.size} bytes, the layout needs {needed} '
                              f'({height} rows of {row_step} bytes)')
    view_fields = view_dtype.fields
    assert view_dtype.names is not None and view_fields is not None  # layout_dtype is structured
    wanted = list(names) if names is not None else list(view_dtype.names)
    packed = np.dtype([(name, view_fields[name][0].newbyteorder('='))
                       for name in wanted])
    if not needed:
        return np.zeros(0, dtype=packed)
    if packed.itemsize == point_step and row_step == width * point_step and \
            packed == view_dtype and packed.isnative:
        # The common case (our own clouds): the bytes are already the packed records.
        return raw[:needed].copy().view(packed)
    # A strided view over rows and points: padding between points and rows is skipped.
    view = np.ndarray(shape=(height, width), dtype=view_dtype, buffer=raw,
                      strides=(row_step, point_step))
    result = np.empty(height * width, dtype=packed)
    for name in wanted:
        result[name] = view[name].reshape((height * width,) + result[name].shape[1:])
    return result


__all__ = [
    'FLOAT32', 'FLOAT64', 'INT8', 'INT16', 'INT32', 'MAX_CLOUD_POINTS', 'POINTFIELD_DTYPES',
    'UINT8', 'UINT16', 'UINT32', 'PointCloudError', 'cloud_fields_of', 'cloud_fields_to_points',
    'layout_dtype', 'points_to_cloud_fields',
]
