"""One radar frame in memory, and its ``sensor_msgs/Image`` layout (docs/raw-frames.md).

The image layout: ``height = chirps per TX * virtual channels`` (row ``chirp * L + channel``),
``width = samples per chirp``, little-endian, encoding ``32FC2`` (complex I/Q as float32 pairs),
``32FC1`` (real samples), or ``16SC2`` / ``16SC1`` for raw ADC counts. The codec here works on
any object with the Image fields (an rclpy message, a rosbags message), so the core stays free
of ROS imports; the header (stamp, frame_id) is the caller's.
"""

from __future__ import annotations

import array
from dataclasses import dataclass
from typing import Protocol, TypedDict

import numpy as np

from fmcw_radar.core.config.radar import MAX_FRAME_VALUES, RadarConfig

#: Encoding -> (numpy dtype of one channel value, channels per pixel, complex).
ENCODINGS: dict[str, tuple[np.dtype, int, bool]] = {
    '32FC2': (np.dtype('<f4'), 2, True),
    '32FC1': (np.dtype('<f4'), 1, False),
    '16SC2': (np.dtype('<i2'), 2, True),
    '16SC1': (np.dtype('<i2'), 1, False),
}


class FrameError(ValueError):
    """A frame (or its message) that disagrees with the configuration or is corrupt."""


@dataclass(frozen=True)
class RadarFrame:
    """Samples of one frame with their acquisition time.

    Attributes
    ----------
    samples : ndarray, shape (chirps_per_frame, num_virtual, samples_per_chirp)
        ``complex64`` for I/Q, ``float32`` for real IF samples. Channel order is the
        configuration's virtual-channel order (TX slot major, then RX).
    stamp_ns : int
        Acquisition time of the frame's first chirp, nanoseconds (ROS time, or simulated time).
    sequence : int
        Frame counter as the source numbered it (gaps mean lost frames).
    chirp_offsets_s : ndarray or None, shape (chirps_per_frame, num_tx)
        Start of each chirp relative to ``stamp_ns`` when it differs from the configured
        uniform timing (``RadarConfig.chirp_start_times_s``), e.g. a recording with jitter.
    missing_bytes : int
        Bytes of the frame that never arrived from the device and were zero-filled (only a
        source that publishes incomplete frames sets it, e.g. ``dca1000.publish_incomplete``);
        0 for a complete frame.
    """

    samples: np.ndarray
    stamp_ns: int
    sequence: int = 0
    chirp_offsets_s: np.ndarray | None = None
    missing_bytes: int = 0

    def chirp_times_s(self, config: RadarConfig) -> np.ndarray:
        """Absolute start time of each chirp, shape (chirps, num_tx), seconds (float64: about
        0.24 us resolution at wall-clock stamps; exact stamps from :meth:`chirp_offsets`)."""
        return self.stamp_ns * 1e-9 + self.chirp_offsets(config)

    def chirp_offsets(self, config: RadarConfig) -> np.ndarray:
        """Start of each chirp relative to ``stamp_ns``, shape (chirps, num_tx), seconds."""
        return config.chirp_start_times_s if self.chirp_offsets_s is None \
            else self.chirp_offsets_s

    def check(self, config: RadarConfig) -> None:
        """Raise FrameError unless shape, dtype and values agree with ``config``
        (:func:`check_samples`)."""
        check_samples(self.samples, config)


def check_samples(samples: object, config: RadarConfig) -> np.ndarray:
    """The one frame validator: shape, sample kind and finite values against ``config``.

    Every consumer of frames (the decoders here, the imaging pipeline, the tracker, the
    driver) validates through this function, once per frame, and gets :class:`FrameError`.

    Parameters
    ----------
    samples : ndarray, shape ``config.frame_shape``
        Complex samples for an I/Q front end, real ones otherwise, of any numeric dtype.
    config : RadarConfig

    Returns
    -------
    ndarray, shape ``config.frame_shape``
        ``complex64`` (I/Q) or ``float32`` (real): the samples, cast without a copy when
        they already have that dtype.

    Raises
    ------
    FrameError
        Not a numeric array, wrong shape, complex where real is configured or the reverse,
        or NaN / infinite values (also values beyond float32, which become infinite).
    """
    if not isinstance(samples, np.ndarray):
        raise FrameError(f'frame samples must be a numpy array, got {type(samples).__name__}')
    if samples.shape != config.frame_shape:
        raise FrameError(f'frame shape {samples.shape} differs from the configured '
                         f'(chirps, channels, samples) = {config.frame_shape}')
    if not (np.issubdtype(samples.dtype, np.number) and samples.dtype.kind != 'm'):
        raise FrameError(f'frame samples have non-numeric dtype {samples.dtype}')
    if np.iscomplexobj(samples) != config.complex_samples:
        kind = 'complex' if np.iscomplexobj(samples) else 'real'
        want = 'complex' if config.complex_samples else 'real'
        raise FrameError(f'frame holds {kind} samples ({samples.dtype}), the configuration '
                         f'says {want}')
    dtype = np.complex64 if config.complex_samples else np.float32
    with np.errstate(over='ignore', invalid='ignore'):  # out of float32 range -> inf, refused
        samples = samples.astype(dtype, copy=False)
    # On the float32 view of complex64 the test is 4x faster than on complex numbers.
    values = samples.view(np.float32) if dtype == np.complex64 and \
        samples.flags.c_contiguous else samples
    if not np.isfinite(values).all():
        bad = int(np.count_nonzero(~np.isfinite(samples)))
        raise FrameError(f'frame holds {bad} non-finite samples (NaN, infinite, or beyond '
                         f'float32)')
    return samples


class ImageLike(Protocol):
    """What the decoder reads of a ``sensor_msgs/Image`` (rosbags or rclpy)."""

    @property
    def height(self) -> int: ...

    @property
    def width(self) -> int: ...

    @property
    def encoding(self) -> str: ...

    @property
    def is_bigendian(self) -> int: ...

    @property
    def step(self) -> int: ...

    @property
    def data(self) -> object: ...


class ImageFields(TypedDict):
    """The ``sensor_msgs/Image`` fields of a frame, but the header."""

    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: np.ndarray


def frame_to_image_fields(samples: np.ndarray, encoding: str | None = None) -> ImageFields:
    """The ``sensor_msgs/Image`` fields (all but the header) for one frame.

    Parameters
    ----------
    samples : ndarray, shape (chirps, channels, samples_per_chirp)
        Complex or real samples.
    encoding : str, optional
        ``32FC2`` / ``32FC1`` (default, by sample kind) or ``16SC2`` / ``16SC1`` for samples
        that are whole ADC counts within int16.

    Returns
    -------
    dict
        ``height, width, encoding, is_bigendian, step, data``; ``data`` is a uint8 ndarray.
    """
    if samples.ndim != 3:
        raise FrameError(f'samples must be (chirps, channels, samples), got shape '
                         f'{samples.shape}')
    is_complex = np.iscomplexobj(samples)
    if encoding is None:
        encoding = '32FC2' if is_complex else '32FC1'
    if encoding not in ENCODINGS:
        raise FrameError(f'encoding {encoding!r} is not one of {sorted(ENCODINGS)}')
    dtype, channels, wants_complex = ENCODINGS[encoding]
    if wants_complex != is_complex:
        raise FrameError(f'encoding {encoding} needs {"complex" if wants_complex else "real"} '
                         'samples')
    chirps, num_channels, width = samples.shape
    if samples.size == 0:
        raise FrameError(f'frame of shape {samples.shape} holds no samples')
    if samples.size > MAX_FRAME_VALUES:
        raise FrameError(f'frame of {samples.size} samples exceeds the largest frame accepted '
                         f'({MAX_FRAME_VALUES})')
    if is_complex and samples.dtype == np.complex64 and samples.flags.c_contiguous and \
            samples.dtype.byteorder in ('=', '<', '|'):
        values = samples.view(np.float32)  # I, Q pairs already in memory order: no copy
    else:
        values = np.stack([samples.real, samples.imag], axis=-1) if is_complex else samples
    if dtype.kind == 'i':
        info = np.iinfo(dtype)
        if np.any(values != np.round(values)) or values.min() < info.min or \
                values.max() > info.max:
            raise FrameError(f'encoding {encoding} holds whole int16 counts only')
    data = np.ascontiguousarray(values, dtype=dtype).reshape(-1).view(np.uint8)
    return {'height': chirps * num_channels, 'width': width, 'encoding': encoding,
            'is_bigendian': 0, 'step': width * channels * dtype.itemsize, 'data': data}


def _message_bytes(data: object) -> np.ndarray:
    """The bytes of a message's ``data`` field as a flat uint8 array (no copy when possible).

    rosbags gives a uint8 ndarray, rclpy an ``array.array('B')``; bytes, bytearray and
    memoryviews work too, and a plain list of ints is converted (slowly) as a last resort.
    """
    if isinstance(data, np.ndarray):
        return np.ascontiguousarray(data).reshape(-1).view(np.uint8)
    if isinstance(data, bytes | bytearray | memoryview | array.array):
        return np.frombuffer(memoryview(data).cast('B'), dtype=np.uint8)
    try:
        return np.asarray(data, dtype=np.uint8).reshape(-1)
    except (TypeError, ValueError, OverflowError) as error:
        raise FrameError(f'image data is not a byte sequence: {error}') from None


def image_to_samples(image: ImageLike, config: RadarConfig) -> np.ndarray:
    """Decode an Image message into frame samples, checking it against ``config``.

    Returns
    -------
    ndarray, shape ``config.frame_shape``
        ``complex64`` or ``float32`` (16-bit counts are converted, not scaled).

    Raises
    ------
    FrameError
        Wrong encoding, dimensions, step, data length, byte order, or non-finite values.
    """
    if image.encoding not in ENCODINGS:
        raise FrameError(f'encoding {image.encoding!r} is not one of {sorted(ENCODINGS)}')
    dtype, channels, is_complex = ENCODINGS[image.encoding]
    if is_complex != config.complex_samples:
        raise FrameError(f'encoding {image.encoding} but the configuration has '
                         f'{"complex" if config.complex_samples else "real"} samples')
    chirps, num_channels, width = config.frame_shape
    if (image.height, image.width) != (chirps * num_channels, width):
        raise FrameError(f'image {image.height} x {image.width} differs from the configured '
                         f'{chirps * num_channels} x {width} (chirps * channels x samples)')
    if image.height * image.width > MAX_FRAME_VALUES:
        raise FrameError('image larger than the largest frame accepted')
    row_bytes = width * channels * dtype.itemsize
    if image.step != row_bytes:
        raise FrameError(f'step {image.step} differs from {row_bytes} (packed rows)')
    raw = _message_bytes(image.data)
    if raw.size != row_bytes * image.height:
        raise FrameError(f'data holds {raw.size} bytes, {row_bytes * image.height} expected')
    values = raw.view(dtype.newbyteorder('>' if image.is_bigendian else '<'))
    # One copy into native float32 (the message buffer is read-only and may be big-endian).
    floats = np.array(values, dtype=np.float32)
    samples: np.ndarray
    if is_complex:
        samples = floats.view(np.complex64).reshape(chirps, num_channels, width)
    else:
        samples = floats.reshape(chirps, num_channels, width)
    return check_samples(samples, config)
