"""Wire formats: this package's serial protocol (frame layout and encoder, the resynchronising
decoder, fault injection; docs/serial-protocol.md), and TI's: the DCA1000EVM's UDP packets and
sample layout (:mod:`.dca1000`) and the mmWave CLI ``.cfg`` (:mod:`.mmwave_cfg`), shared by
``fmcw-radar import`` and the live ``dca1000`` source."""

from fmcw_radar.core.protocol.decoder import DecodedFrame, DecoderStats, StreamDecoder
from fmcw_radar.core.protocol.wire import (
    HEADER_LENGTH,
    PROTOCOL_VERSION,
    SYNC_WORD,
    FrameHeader,
    SampleFormat,
    WireError,
    default_sample_format,
    encode_frame,
    max_frame_length,
    parse_header,
    payload_to_samples,
)

__all__ = [
    'HEADER_LENGTH',
    'PROTOCOL_VERSION',
    'SYNC_WORD',
    'DecodedFrame',
    'DecoderStats',
    'FrameHeader',
    'SampleFormat',
    'StreamDecoder',
    'WireError',
    'default_sample_format',
    'encode_frame',
    'max_frame_length',
    'parse_header',
    'payload_to_samples',
]
