"""``fmcw-radar simulate SCENARIO --out BAG``: simulated raw frames, config and truth to a bag.

Topics (docs/raw-frames.md): ``/radar/frames`` (sensor_msgs/Image), ``/radar/config``
(std_msgs/String YAML, transient local), ``/radar/truth/targets`` (PointCloud2),
``/radar/truth/chirp_ranges`` and ``/radar/truth/chirp_velocities`` (Float64MultiArray).

Stamps start at ``--start-time``, else at the scenario's ``start_time_s`` when it sets one, else
at the current wall-clock time (whole milliseconds), like a real recording: a stamp of zero
means "the latest transform" to tf2, so it is never written.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

from fmcw_radar.cli.commands.import_cmd import start_time_ns
from fmcw_radar.core.config import ConfigError
from fmcw_radar.core.io import BagError
from fmcw_radar.core.io.bag import STORAGES
from fmcw_radar.core.io.messages import DEFAULT_FRAME_ID
from fmcw_radar.core.io.simulated import write_simulated_bag
from fmcw_radar.core.simulation import Simulator, load_scenario
from fmcw_radar.core.simulation.scenario import MAX_FRAMES

SOURCE = 'fmcw-radar simulate'


def _frames_argument(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if not 1 <= value <= MAX_FRAMES:
        raise argparse.ArgumentTypeError(f'{value} is not in 1..{MAX_FRAMES}')
    return value


def start_time_s(requested: str | None, scenario_start_s: float) -> float:
    """Stamp of frame 0 (Unix seconds, > 0): ``--start-time``, the scenario's, or now.

    Raises
    ------
    ConfigError
        If ``--start-time`` is not a positive number of seconds.
    """
    start_ns = start_time_ns(requested, SOURCE)
    if start_ns is not None:
        if start_ns <= 0:
            raise ConfigError('--start-time', requested, 'seconds since the Unix epoch (> 0: a '
                              'zero stamp means "latest" to tf2)', SOURCE)
        return start_ns * 1e-9
    if scenario_start_s > 0:
        return scenario_start_s
    return round(time.time(), 3)


def _run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    scenario = dataclasses.replace(
        scenario, start_time_s=start_time_s(args.start_time, scenario.start_time_s))
    simulator = Simulator(scenario)
    total = args.frames or simulator.num_frames
    show = sys.stderr.isatty() and not args.quiet

    def progress(done: int, count: int) -> None:
        if show and (done == count or done % max(1, count // 100) == 0):
            print(f'\rsimulating {done}/{count} frames', end='', file=sys.stderr, flush=True)

    try:
        result = write_simulated_bag(simulator, args.out, storage=args.storage,
                                     num_frames=total, frame_id=args.frame_id,
                                     truth=not args.no_truth, progress=progress)
    except BagError as error:
        if show:
            print(file=sys.stderr)
        if 'exists already' in str(error):
            raise ConfigError('--out', args.out, 'a path that does not exist yet',
                              'fmcw-radar simulate') from None
        print(f'error: {error}', file=sys.stderr)
        return 1
    if show:
        print(file=sys.stderr)
    if not args.quiet:
        config = simulator.config
        span_s = (result.end_ns - result.start_ns) * 1e-9 + config.frame_period_s
        print(f'{result.path}: {result.frames} frames of {config.name or "radar"} '
              f'{config.frame_shape} ({span_s:.3f} s), storage {args.storage}')
        for topic, count in sorted(result.message_counts.items()):
            print(f'  {topic:<32} {count:>8} messages')
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'simulate', help='simulate a scenario into a raw-frame bag',
        description='Simulate SCENARIO (a YAML file or a name from config/scenarios) and write '
                    'its raw frames, radar configuration and ground truth to a new rosbag2 bag. '
                    'Topics: /radar/frames (sensor_msgs/Image), /radar/config (std_msgs/String '
                    'YAML, transient local), /radar/truth/targets (sensor_msgs/PointCloud2), '
                    '/radar/truth/chirp_ranges and /radar/truth/chirp_velocities '
                    '(std_msgs/Float64MultiArray). The bag appears only when complete.')
    parser.add_argument('scenario', metavar='SCENARIO', help='scenario file or name')
    parser.add_argument('--out', required=True, metavar='BAG',
                        help='bag directory to create (must not exist)')
    parser.add_argument('--storage', choices=sorted(STORAGES), default='mcap',
                        help='storage plugin (default mcap)')
    parser.add_argument('--frames', type=_frames_argument, metavar='N',
                        help="frames to write (default: the scenario's num_frames/duration)")
    parser.add_argument('--frame-id', default=DEFAULT_FRAME_ID,
                        help=f'header.frame_id of the messages (default {DEFAULT_FRAME_ID})')
    parser.add_argument('--start-time', metavar='SECONDS',
                        help="stamp of frame 0, Unix seconds > 0 (default: the scenario's "
                             'start_time_s when set, else the current time)')
    parser.add_argument('--no-truth', action='store_true', help='omit the ground-truth topics')
    parser.add_argument('--quiet', action='store_true', help='print nothing on success')
    parser.set_defaults(func=_run)
