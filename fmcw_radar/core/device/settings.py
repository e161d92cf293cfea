"""Settings of the radar driver (the ``driver_node`` parameters), as a configuration section."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from fmcw_radar.core.config import ConfigError, spec

#: Scenario streamed by the simulator source when none is given (config/scenarios).
DEFAULT_SCENARIO = 'demo_room_60ghz'
#: Radar configuration of the serial source when none is given.
DEFAULT_SERIAL_CONFIG = 'iwr6843_60ghz'


@dataclass(frozen=True)
class DriverSettings:
    """Where frames come from and how they are read, stamped and published."""

    source: Literal['simulator', 'serial', 'bag'] = field(default='simulator', metadata=spec(
        'frame source: simulator (built in), serial (front end on the wire protocol) or bag'))
    port: str = field(default='/dev/ttyUSB0', metadata=spec(
        'serial source: device path or pyserial URL (socket://127.0.0.1:PORT, loop://)'))
    baud: int = field(default=921_600, metadata=spec(
        'serial source: baud rate (ignored by pty and socket ports)', min=300,
        max=20_000_000, unit='bit/s'))
    config_file: str = field(default='', metadata=spec(
        'radar configuration file or preset; empty: the scenario radar (simulator), '
        f'{DEFAULT_SERIAL_CONFIG} (serial), the bag /radar/config (bag)'))
    scenario: str = field(default=DEFAULT_SCENARIO, metadata=spec(
        'simulator source: scenario file or name in config/scenarios'))
    bag: str = field(default='', metadata=spec('bag source: raw-frame bag directory'))
    loop: bool = field(default=True, metadata=spec(
        'bag source: start again at the end (false: stop publishing)'))
    frame_rate: float = field(default=0.0, metadata=spec(
        "frames per second of the simulator and bag sources and the rate expected from the "
        "serial source (0: the configuration's frame period)", min=0.0, max=1000.0, unit='Hz'))
    frame_id: str = field(default='radar_link', metadata=spec(
        'frame_id of the published images (no leading slash)'))
    encoding: Literal['float32', 'int16'] = field(default='float32', metadata=spec(
        'published samples: float32 (32FC2 / 32FC1) or int16 ADC counts (16SC2 / 16SC1, half '
        'the bytes; serial int16 formats and int16 bags only: a frame that is not whole '
        'counts is dropped and counted)'))
    read_size: int = field(default=1 << 16, metadata=spec(
        'serial source: most bytes per read', min=64, max=1 << 24, unit='bytes'))
    read_timeout_s: float = field(default=0.01, metadata=spec(
        'serial source: a read returns what arrived within this time', min=0.001, max=1.0,
        unit='s'))
    reconnect_initial_s: float = field(default=0.1, metadata=spec(
        'serial source: first delay before reopening a lost port', min=0.01, max=60.0,
        unit='s'))
    reconnect_max_s: float = field(default=5.0, metadata=spec(
        'serial source: longest reconnect delay (doubling from reconnect_initial_s)',
        min=0.01, max=300.0, unit='s'))
    clock_window: int = field(default=64, metadata=spec(
        'serial source: frames in the min-offset window mapping device time to ROS time',
        min=1, max=10_000))
    clock_warmup: int = field(default=4, metadata=spec(
        'serial source: frames held after a (re)connect until the offset window settles',
        min=1, max=100))
    stale_after_s: float = field(default=2.0, metadata=spec(
        'diagnostics WARN when no frame arrived for this long', min=0.1, max=3600.0, unit='s'))

    def validate(self, prefix: str) -> None:
        """Cross-field checks."""
        key = f'{prefix}.' if prefix else ''
        if self.reconnect_max_s < self.reconnect_initial_s:
            raise ConfigError(f'{key}reconnect_max_s', self.reconnect_max_s,
                              f'>= reconnect_initial_s ({self.reconnect_initial_s})')
        if self.frame_id.startswith('/') or not self.frame_id:
            raise ConfigError(f'{key}frame_id', self.frame_id, 'a non-empty id without a leading /')
        if self.encoding == 'int16' and self.source == 'simulator':
            raise ConfigError(f'{key}encoding', self.encoding,
                              'float32 with the simulator source (its samples are not ADC '
                              'counts)')
        if self.source == 'bag' and not self.bag:
            raise ConfigError(f'{key}bag', self.bag, 'the bag directory (source is bag)')
