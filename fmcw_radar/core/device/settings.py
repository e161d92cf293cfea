"""Settings of the radar driver (the ``driver_node`` parameters): common keys plus one section per
source.

Layout (the same as ROS parameters and as a YAML / ROS 2 parameters file)::

    source: serial                 # simulator | serial | bag | dca1000 | ifx
    config_file: iwr6843_60ghz     # common keys: frame_rate, frame_id, encoding, reconnect ...
    serial:    {port: /dev/ttyUSB0, baud: 921600, read_size: 65536, read_timeout_s: 0.01}
    simulator: {scenario: demo_room_60ghz}
    bag:       {path: /data/run1, loop: true}
    dca1000:   {cli_config: x.cfg, cli_port: /dev/ttyUSB0, host_ip: 192.168.33.30, ...}
    ifx:       {config_json: '', device: '', frame_timeout_s: 1.0, ...}

Each section is a frozen dataclass that validates itself; :class:`DriverSettings` checks what
spans sections (a bag path when the source is ``bag``, ``int16`` refused for the simulator).
The flat names of earlier releases (``port``, ``baud``, ``read_size``, ``read_timeout_s``,
``scenario``, ``bag`` as a path, ``loop``) still work: :func:`migrate_deprecated` moves them to
their section and returns one warning per name (:data:`DEPRECATED_NAMES`).
"""

from __future__ import annotations

import ipaddress
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, Literal

from fmcw_radar.core.config import ConfigError, build, spec

#: Scenario streamed by the simulator source when none is given (config/scenarios).
DEFAULT_SCENARIO = 'demo_room_60ghz'
#: Radar configuration of the serial and ifx sources when none is given.
DEFAULT_SERIAL_CONFIG = 'iwr6843_60ghz'
#: Radar configuration of the ifx source when neither config_file nor ifx.config_json is given.
DEFAULT_IFX_CONFIG = 'bgt60tr13c_60ghz'

#: Names of the sources (the keys of :data:`fmcw_radar.core.device.source.SOURCES`).
SourceName = Literal['simulator', 'serial', 'bag', 'dca1000', 'ifx']


@dataclass(frozen=True)
class SerialSettings:
    """``serial.*``: a front end speaking this package's wire protocol (docs/serial-protocol.md)."""

    port: str = field(default='/dev/ttyUSB0', metadata=spec(
        'device path or pyserial URL (socket://127.0.0.1:PORT, loop://)'))
    baud: int = field(default=921_600, metadata=spec(
        'baud rate (ignored by pty and socket ports)', min=300, max=20_000_000, unit='bit/s'))
    read_size: int = field(default=1 << 16, metadata=spec(
        'most bytes per read', min=64, max=1 << 24, unit='bytes'))
    read_timeout_s: float = field(default=0.01, metadata=spec(
        'a read returns what arrived within this time', min=0.001, max=1.0, unit='s'))

    def validate(self, prefix: str) -> None:
        if not self.port:
            raise ConfigError(_key(prefix, 'port'), self.port, 'a device path or pyserial URL')


@dataclass(frozen=True)
class SimulatorSettings:
    """``simulator.*``: the built-in FMCW simulator."""

    scenario: str = field(default=DEFAULT_SCENARIO, metadata=spec(
        'scenario file or name in config/scenarios'))

    def validate(self, prefix: str) -> None:
        if not self.scenario:
            raise ConfigError(_key(prefix, 'scenario'), self.scenario,
                              'a scenario file or name')


@dataclass(frozen=True)
class BagSettings:
    """``bag.*``: replay of a raw-frame bag."""

    path: str = field(default='', metadata=spec('raw-frame bag directory'))
    loop: bool = field(default=True, metadata=spec(
        'start again at the end (false: stop publishing)'))


@dataclass(frozen=True)
class Dca1000Settings:
    """``dca1000.*``: a TI xWR68xx/18xx radar (UART CLI) streaming through a DCA1000EVM (UDP)."""

    cli_config: str = field(default='', metadata=spec(
        'mmWave .cfg file sent to the radar CLI (also the radar configuration), or the name '
        'of a shipped one in config/mmwave (iwr6843isk_dca1000)'))
    cli_port: str = field(default='', metadata=spec(
        "radar CLI serial port or pyserial URL; '' = someone else configures the radar "
        '(mmWave Studio): only the card is driven'))
    cli_baud: int = field(default=115_200, metadata=spec(
        'CLI baud rate', min=300, max=20_000_000, unit='bit/s'))
    host_ip: str = field(default='192.168.33.30', metadata=spec(
        'this computer\'s address on the card\'s network (sockets bind to it only)'))
    fpga_ip: str = field(default='192.168.33.180', metadata=spec(
        'the card\'s address (only its datagrams are accepted)'))
    config_port: int = field(default=4096, metadata=spec(
        'UDP port of the card commands (host and card)', min=1, max=65535))
    data_port: int = field(default=4098, metadata=spec(
        'UDP port of the ADC data (host)', min=1, max=65535))
    publish_incomplete: bool = field(default=False, metadata=spec(
        'publish frames with missing bytes zero-filled (false: drop and count them)'))
    iq_order: Literal['auto', 'iq', 'qi'] = field(default='auto', metadata=spec(
        "I/Q order of each sample pair: auto (from adcbufCfg's sample swap), iq or qi"))
    board: str = field(default='iwr6843isk', metadata=spec(
        'antenna layout preset (fmcw_radar.core.config.boards: iwr6843isk, iwr6843aop, '
        'iwr1843boost, awr1843boost)'))

    def validate(self, prefix: str) -> None:
        from fmcw_radar.core.config.boards import BOARDS

        for name in ('host_ip', 'fpga_ip'):
            value = getattr(self, name)
            try:
                ipaddress.IPv4Address(value)
            except ValueError:
                raise ConfigError(_key(prefix, name), value, 'an IPv4 address') from None
        if self.host_ip == self.fpga_ip:
            raise ConfigError(_key(prefix, 'fpga_ip'), self.fpga_ip,
                              f'an address other than host_ip ({self.host_ip})')
        if self.config_port == self.data_port:
            raise ConfigError(_key(prefix, 'data_port'), self.data_port,
                              f'a port other than config_port ({self.config_port})')
        if self.board not in BOARDS:
            raise ConfigError(_key(prefix, 'board'), self.board,
                              'one of ' + ', '.join(sorted(BOARDS)))


@dataclass(frozen=True)
class IfxSettings:
    """``ifx.*``: an Infineon BGT60 radar through Infineon's Radar SDK (``ifxradarsdk``)."""

    config_json: str = field(default='', metadata=spec(
        "ifxdaq config.json giving the chirp sequence; '' = built from config_file (default "
        f'{DEFAULT_IFX_CONFIG})'))
    device: str = field(default='', metadata=spec(
        "UUID (serial number) of the board to open; '' = the first one found"))
    frame_timeout_s: float = field(default=1.0, metadata=spec(
        'a frame not delivered within this time is an acquisition error (reconnect)',
        min=0.01, max=60.0, unit='s'))
    tx_power_level: int = field(default=31, metadata=spec(
        'TX power level of the sequence (SDK units)', min=0, max=31))
    if_gain_db: int = field(default=33, metadata=spec(
        'IF gain of the sequence', min=18, max=60, unit='dB'))
    hp_cutoff_hz: int = field(default=80_000, metadata=spec(
        'high-pass cutoff of the sequence', min=20_000, max=1_000_000, unit='Hz'))
    lp_cutoff_hz: int = field(default=500_000, metadata=spec(
        'anti-alias low-pass cutoff of the sequence', min=100_000, max=5_000_000, unit='Hz'))


@dataclass(frozen=True)
class DriverSettings:
    """Where frames come from and how they are read, stamped and published."""

    source: SourceName = field(default='simulator', metadata=spec(
        'frame source: simulator (built in), serial (front end on the wire protocol), bag, '
        'dca1000 (TI radar + DCA1000EVM) or ifx (Infineon BGT60 through its SDK)'))
    config_file: str = field(default='', metadata=spec(
        'radar configuration file or preset; empty: the scenario radar (simulator), '
        f'{DEFAULT_SERIAL_CONFIG} (serial), the bag /radar/config (bag), the .cfg (dca1000), '
        f'ifx.config_json or {DEFAULT_IFX_CONFIG} (ifx)'))
    frame_rate: float = field(default=0.0, metadata=spec(
        "frames per second of the simulator and bag sources and the rate expected from live "
        "sources (0: the configuration's frame period)", min=0.0, max=1000.0, unit='Hz'))
    frame_id: str = field(default='radar_link', metadata=spec(
        'frame_id of the published images (no leading slash)'))
    encoding: Literal['auto', 'float32', 'int16'] = field(default='auto', metadata=spec(
        'published samples: float32 (32FC2 / 32FC1), int16 ADC counts (16SC2 / 16SC1, half '
        'the bytes; a frame that is not whole counts is dropped and counted) or auto (int16 '
        'for dca1000, float32 otherwise)'))
    reconnect_initial_s: float = field(default=0.1, metadata=spec(
        'live sources: first delay before reopening a lost device', min=0.01, max=60.0,
        unit='s'))
    reconnect_max_s: float = field(default=5.0, metadata=spec(
        'live sources: longest reconnect delay (doubling from reconnect_initial_s)',
        min=0.01, max=300.0, unit='s'))
    clock_window: int = field(default=64, metadata=spec(
        'live sources: frames in the min-offset window mapping device time to ROS time',
        min=1, max=10_000))
    clock_warmup: int = field(default=4, metadata=spec(
        'live sources: frames held after a (re)connect until the offset window settles',
        min=1, max=100))
    stale_after_s: float = field(default=2.0, metadata=spec(
        'diagnostics WARN when no frame arrived for this long', min=0.1, max=3600.0, unit='s'))
    serial: SerialSettings = field(default_factory=SerialSettings, metadata=spec(
        'serial source settings'))
    simulator: SimulatorSettings = field(default_factory=SimulatorSettings, metadata=spec(
        'simulator source settings'))
    bag: BagSettings = field(default_factory=BagSettings, metadata=spec('bag source settings'))
    dca1000: Dca1000Settings = field(default_factory=Dca1000Settings, metadata=spec(
        'dca1000 source settings'))
    ifx: IfxSettings = field(default_factory=IfxSettings, metadata=spec(
        'ifx source settings'))

    @property
    def sample_encoding(self) -> Literal['float32', 'int16']:
        """The encoding actually published (``auto`` resolved for the source)."""
        if self.encoding == 'auto':
            return 'int16' if self.source == 'dca1000' else 'float32'
        return self.encoding

    def validate(self, prefix: str) -> None:
        """Cross-field checks."""
        if self.reconnect_max_s < self.reconnect_initial_s:
            raise ConfigError(_key(prefix, 'reconnect_max_s'), self.reconnect_max_s,
                              f'>= reconnect_initial_s ({self.reconnect_initial_s})')
        if self.frame_id.startswith('/') or not self.frame_id:
            raise ConfigError(_key(prefix, 'frame_id'), self.frame_id,
                              'a non-empty id without a leading /')
        if self.encoding == 'int16' and self.source == 'simulator':
            raise ConfigError(_key(prefix, 'encoding'), self.encoding,
                              'float32 with the simulator source (its samples are not ADC '
                              'counts)')
        if self.source == 'bag' and not self.bag.path:
            raise ConfigError(_key(prefix, 'bag.path'), self.bag.path,
                              'the bag directory (source is bag)')
        if self.source == 'dca1000' and not self.dca1000.cli_config:
            raise ConfigError(_key(prefix, 'dca1000.cli_config'), self.dca1000.cli_config,
                              'the mmWave .cfg file (source is dca1000)')


def _key(prefix: str, name: str) -> str:
    return f'{prefix}.{name}' if prefix else name


#: Flat driver parameter names of earlier releases -> their dotted name now.
DEPRECATED_NAMES: dict[str, str] = {
    'port': 'serial.port',
    'baud': 'serial.baud',
    'read_size': 'serial.read_size',
    'read_timeout_s': 'serial.read_timeout_s',
    'scenario': 'simulator.scenario',
    'bag': 'bag.path',
    'loop': 'bag.loop',
}


def section_default(dotted: str) -> object:
    """Default value of a dotted :class:`DriverSettings` name (``serial.port``)."""
    cls: Any = DriverSettings
    value: Any = None
    for part in dotted.split('.'):
        item = next(f for f in fields(cls) if f.name == part)
        if item.default is not MISSING:
            value = item.default
        elif item.default_factory is not MISSING:
            value = item.default_factory()
        cls = type(value)
    return value


def migrate_deprecated(values: Mapping[str, object]) -> tuple[dict[str, object], list[str]]:
    """Move deprecated flat names to their sections.

    Parameters
    ----------
    values : mapping
        Dotted parameter names (``serial.port``, ``port``, ...) to values; a value of None is
        unset and ignored.

    Returns
    -------
    values : dict
        The same values with every deprecated name replaced by its new name.
    warnings : list of str
        One deprecation message per deprecated name used.

    Raises
    ------
    ConfigError
        When a deprecated name and its new name are both given (new name not at its default)
        with different values.
    """
    migrated = {name: value for name, value in values.items() if name not in DEPRECATED_NAMES}
    warnings = []
    for old, new in DEPRECATED_NAMES.items():
        value = values.get(old)
        if value is None:
            continue
        given = migrated.get(new)
        if given is not None and given != section_default(new) and given != value:
            raise ConfigError(old, value, f'only one of {old} (deprecated) and {new} '
                              f'(given as {given!r})')
        migrated[new] = value
        warnings.append(f'driver parameter {old!r} is deprecated: use {new!r} '
                        f'(value {value!r} used)')
    return migrated, warnings


def flatten(mapping: Mapping[str, object], prefix: str = '') -> dict[str, object]:
    """Nested sections -> dotted names (``{'serial': {'port': x}}`` -> ``{'serial.port': x}``)."""
    flat: dict[str, object] = {}
    for name, value in mapping.items():
        dotted = f'{prefix}.{name}' if prefix else str(name)
        if isinstance(value, Mapping):
            flat.update(flatten(value, dotted))
        else:
            flat[dotted] = value
    return flat


def nest(values: Mapping[str, object]) -> dict[str, object]:
    """Dotted names -> nested sections (the inverse of :func:`flatten`)."""
    document: dict[str, object] = {}
    for dotted, value in values.items():
        *parents, leaf = dotted.split('.')
        target = document
        for part in parents:
            section = target.setdefault(part, {})
            if not isinstance(section, dict):
                raise ConfigError(dotted, value, f'{part} is a section, not a value')
            target = section
        target[leaf] = value
    return document


def build_driver_settings(mapping: Mapping[str, object] | None, prefix: str = ''
                          ) -> tuple[DriverSettings, list[str]]:
    """Build :class:`DriverSettings` from a (YAML) mapping that may use deprecated flat names.

    Returns the settings and the deprecation warnings (see :func:`migrate_deprecated`).
    """
    values, warnings = migrate_deprecated(flatten(mapping or {}))
    return build(DriverSettings, nest(values), prefix=prefix), warnings


__all__ = [
    'DEFAULT_IFX_CONFIG',
    'DEFAULT_SCENARIO',
    'DEFAULT_SERIAL_CONFIG',
    'DEPRECATED_NAMES',
    'BagSettings',
    'Dca1000Settings',
    'DriverSettings',
    'IfxSettings',
    'SerialSettings',
    'SimulatorSettings',
    'SourceName',
    'build_driver_settings',
    'flatten',
    'migrate_deprecated',
    'nest',
    'section_default',
]
