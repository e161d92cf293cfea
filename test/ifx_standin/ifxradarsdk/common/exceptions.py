# ruff: noqa: N818 -- the class names are the SDK's
"""Stand-in of ``ifxradarsdk.common.exceptions``: the SDK's error classes (by their names)."""


class GeneralError(Exception):
    """Base of every SDK error (the real one carries the SDK error code)."""


class ErrorDevBase(GeneralError):
    pass


class ErrorNoDevice(ErrorDevBase):
    """No device compatible to Radar SDK was found."""


class ErrorDeviceBusy(ErrorDevBase):
    """The connected device is busy."""


class ErrorCommunicationError(ErrorDevBase):
    """The communication between host computer and device is disturbed."""


class ErrorTimeout(ErrorDevBase):
    """The device did not acquire a complete time domain data frame within the expected time."""


class ErrorFifoOverflow(ErrorDevBase):
    """The device stopped acquisition of time domain data due to an internal buffer overflow."""


class ErrorRfOutOfRange(ErrorDevBase):
    """The requested FMCW start and end frequency are not in the supported RF range."""


class ErrorChirpRateOutOfRange(ErrorDevBase):
    """The requested chirp-to-chirp time cannot be applied."""


class ErrorFrameAcquisitionFailed(ErrorDevBase):
    """The device does not succeed to capture ADC raw data."""
