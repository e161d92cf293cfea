"""Stand-in of ``ifxradarsdk.fmcw.DeviceFmcw``: a BGT60TR13C playing tones (see ../README.md)."""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import asdict

import numpy as np

from ifxradarsdk.common import exceptions
from ifxradarsdk.fmcw.types import FmcwSequenceElement, FmcwSimpleSequenceConfig

SPEED_OF_LIGHT = 299_792_458.0


class _State:
    """Behaviour and counters shared by every device instance of the process."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.configure(**json.loads(os.environ.get('IFX_STANDIN', '{}')))

    def configure(self, **options: object) -> None:
        self.options = {'targets': [[1.0, 600.0]], 'rx_amplitudes': [1.0, 0.66, 0.33],
                        'no_device_opens': 0, 'fifo_overflow_at': None, 'stall_at': None,
                        'stall_s': 0.0, 'reject': None, 'log': None, 'seed': 1, **options}
        self.opens = 0
        self.frames = 0
        self.sequences: list[dict] = []
        self.starts: list[float] = []      # time.monotonic() of each acquisition start


state = _State()


class DeviceFmcw:
    def __init__(self, uuid: str | None = None, port: str | None = None,
                 sensor_type: object | None = None, handle: object | None = None) -> None:
        with state.lock:
            state.opens += 1
            if state.opens <= int(state.options['no_device_opens']):
                raise exceptions.ErrorNoDevice('no compatible device found')
        self.uuid = uuid or '0123456789abcdef0123456789abcdef'
        self.sequence: FmcwSimpleSequenceConfig | None = None
        self.started_at: float | None = None
        self.index = 0
        self.rng = np.random.default_rng(int(state.options['seed']))

    @classmethod
    def get_list(cls, sensor_type: object | None = None) -> list[str]:
        return ['0123456789abcdef0123456789abcdef']

    @classmethod
    def create_simple_sequence(cls, config: FmcwSimpleSequenceConfig) -> FmcwSequenceElement:
        return FmcwSequenceElement(config)

    def get_board_uuid(self) -> str:
        return self.uuid

    def set_acquisition_sequence(self, first_element: FmcwSequenceElement) -> None:
        config = first_element.config
        reject = state.options['reject']
        if reject:
            raise getattr(exceptions, str(reject))(f'stand-in rejects the sequence ({reject})')
        chirp = config.chirp
        if not 57e9 <= chirp.start_frequency_Hz < chirp.end_frequency_Hz <= 64e9:
            raise exceptions.ErrorRfOutOfRange('start and end frequency not in 57..64 GHz')
        if chirp.num_samples / chirp.sample_rate_Hz > config.chirp_repetition_time_s:
            raise exceptions.ErrorChirpRateOutOfRange('chirp longer than its repetition time')
        self.sequence = config
        record = asdict(config)
        with state.lock:
            state.sequences.append(record)
        if state.options['log']:
            with open(str(state.options['log']), 'a', encoding='utf-8') as log:
                log.write(json.dumps(record) + '\n')

    def start_acquisition(self) -> None:
        if self.started_at is None:
            self.started_at = time.monotonic()
            with state.lock:
                state.starts.append(self.started_at)

    def stop_acquisition(self) -> None:
        self.started_at = None

    def _frame(self) -> np.ndarray:
        config = self.sequence
        chirp = config.chirp
        rx = [bit for bit in range(3) if chirp.rx_mask >> bit & 1]
        times = np.arange(chirp.num_samples) / chirp.sample_rate_Hz
        slope = (chirp.end_frequency_Hz - chirp.start_frequency_Hz) / \
            (chirp.num_samples / chirp.sample_rate_Hz)
        counts = np.full((len(rx), config.num_chirps, chirp.num_samples), 2048.0)
        amplitudes = np.asarray(state.options['rx_amplitudes'], float)[rx]
        for range_m, amplitude in state.options['targets']:
            beat = 2 * range_m * slope / SPEED_OF_LIGHT
            tone = np.cos(2 * np.pi * beat * times + 0.3 * np.arange(config.num_chirps)[:, None])
            counts += amplitude * amplitudes[:, None, None] * tone[None]
        counts += self.rng.normal(0.0, 2.0, counts.shape)
        return (np.clip(np.rint(counts), 0, 4095) / 4095.0).astype(np.float32)

    def get_next_frame(self, timeout_ms: int | None = None) -> list[np.ndarray]:
        if self.sequence is None:
            raise exceptions.ErrorFrameAcquisitionFailed('no acquisition sequence set')
        self.start_acquisition()
        config = self.sequence
        with state.lock:
            number = state.frames
        # Frame k is complete after its last chirp: start + k * T + chirps * chirp time.
        due = self.started_at + self.index * config.frame_repetition_time_s + \
            config.num_chirps * config.chirp_repetition_time_s
        if state.options['fifo_overflow_at'] is not None and \
                number == int(state.options['fifo_overflow_at']):
            time.sleep(max(0.0, due - time.monotonic()))
            with state.lock:
                state.frames += 1     # this frame is lost in the overflow
            self.started_at = None
            raise exceptions.ErrorFifoOverflow('acquisition stopped: FIFO overflow')
        if state.options['stall_at'] is not None and number == int(state.options['stall_at']):
            due += float(state.options['stall_s'])
        wait = due - time.monotonic()
        if timeout_ms and wait > timeout_ms / 1000:
            time.sleep(timeout_ms / 1000)
            with state.lock:
                state.frames += 1
            self.index += 1
            raise exceptions.ErrorTimeout('no complete frame within the timeout')
        if wait > 0:
            time.sleep(wait)
        frame = self._frame()
        with state.lock:
            state.frames += 1
        self.index += 1
        return [frame]

    def __enter__(self) -> DeviceFmcw:
        return self

    def __exit__(self, *exc: object) -> None:
        self.sequence = None
