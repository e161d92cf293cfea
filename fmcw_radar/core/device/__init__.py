"""Front ends without ROS: one frame-source interface, its sources, the clock and the emulator.

:func:`open_source` builds any source of :data:`SOURCES` from the driver settings
(:mod:`fmcw_radar.core.device.source`); live sources (serial, DCA1000, Infineon SDK) are one
:class:`StreamingSource` each, over a link and a decoder (:mod:`fmcw_radar.core.device.streaming`).
"""

from fmcw_radar.core.device.clock import DeviceClock
from fmcw_radar.core.device.emulator import AdcScaler, DeviceEmulator, EmulatorStats
from fmcw_radar.core.device.serial_source import SerialFrameSource
from fmcw_radar.core.device.source import (
    SOURCES,
    FrameSource,
    SourceContext,
    SourceStats,
    open_source,
    register_source,
)
from fmcw_radar.core.device.streaming import (
    Backoff,
    DecodedFrame,
    DecoderCounters,
    LinkError,
    StreamingSource,
)
from fmcw_radar.core.device.transports import PtyTransport, SocketTransport, parse_socket_url

__all__ = [
    'SOURCES',
    'AdcScaler',
    'Backoff',
    'DecodedFrame',
    'DecoderCounters',
    'DeviceClock',
    'DeviceEmulator',
    'EmulatorStats',
    'FrameSource',
    'LinkError',
    'PtyTransport',
    'SerialFrameSource',
    'SocketTransport',
    'SourceContext',
    'SourceStats',
    'StreamingSource',
    'open_source',
    'parse_socket_url',
    'register_source',
]
