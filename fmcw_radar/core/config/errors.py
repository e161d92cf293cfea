"""The one error type raised for invalid configuration."""

from __future__ import annotations


class ConfigError(ValueError):
    """Invalid configuration: names the source, the key, the offending value and what is allowed.

    Parameters
    ----------
    key : str
        Dotted path of the offending key, e.g. ``radar.profile.sample_rate_hz``.
    value : object
        The value found (``None`` when the key is missing).
    allowed : str
        What would have been accepted, in words.
    source : str, optional
        File name or other origin of the configuration.
    """

    def __init__(self, key: str, value: object, allowed: str, source: str = '<memory>') -> None:
        self.key = key
        self.value = value
        self.allowed = allowed
        self.source = source
        super().__init__(f'{source}: {key} = {value!r}: {allowed}')

    def with_source(self, source: str) -> ConfigError:
        """Return a copy of this error that names ``source``."""
        return ConfigError(self.key, self.value, self.allowed, source)
