"""``fmcw-radar process IN_BAG --out OUT_BAG``: imaging and tracking over a bag, without ROS.

Exit status: 0 success; 1 bad bag content (corrupt, truncated, no frames, frames that disagree
with the configuration), the message naming the topic and message index; 2 bad configuration,
parameters or arguments. On failure no output bag is left, with one exception: damaged MCAP
chunks in the input (their CRC fails) lose only their own frames, the output is written from
the intact chunks, the summary printed, and the exit status is 1 with an error naming each
damaged chunk's topics and the messages lost.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fmcw_radar.core.config import build_section, load_document, load_radar_config
from fmcw_radar.core.io import BagError

if TYPE_CHECKING:  # imported when asked for (imaging pulls in scipy)
    from fmcw_radar.core.imaging import ImagingParams
    from fmcw_radar.core.tracking import TrackingParams


def load_params(path: str | None, *, imaging: bool = True, tracking: bool = True
                ) -> tuple[ImagingParams | None, TrackingParams | None]:
    """``ImagingParams`` and ``TrackingParams`` from a YAML file's ``imaging:`` / ``tracking:``.

    ROS 2 parameter-file wrapping (``/**: ros__parameters:``) and dotted keys are accepted
    (``fmcw_radar.core.config.load_document``). Without a file, both are the defaults; a part
    that is not asked for is None (and its section is not checked).
    """
    document: dict[str, Any] = {}
    source = '<defaults>'
    if path is not None:
        document, resolved = load_document(path)
        source = str(resolved)
    imaging_params: ImagingParams | None = None
    tracking_params: TrackingParams | None = None
    if imaging:
        from fmcw_radar.core.imaging import ImagingParams
        imaging_params = build_section(ImagingParams, document, 'imaging', source)
    if tracking:
        from fmcw_radar.core.tracking import TrackingParams
        tracking_params = build_section(TrackingParams, document, 'tracking', source)
    return imaging_params, tracking_params


def run(args: argparse.Namespace) -> int:
    from fmcw_radar.core.offline.process import DamagedInputError, ProcessOptions, process_bag

    config = load_radar_config(args.config) if args.config else None
    imaging_params, tracking_params = load_params(args.params, imaging=not args.no_image,
                                                  tracking=args.track)
    options = ProcessOptions(image=not args.no_image, track=args.track, storage=args.storage,
                             progress=True if args.progress else None,
                             plot_dir=Path(args.plot) if args.plot else None,
                             overwrite=args.overwrite,
                             truth_bag=Path(args.truth) if args.truth else None)
    try:
        summary = process_bag(args.in_bag, args.out, config=config,
                              imaging_params=imaging_params, tracking_params=tracking_params,
                              options=options, progress_stream=sys.stderr)
    except DamagedInputError as error:
        print(error.summary.table())
        print(f'error: {error}', file=sys.stderr)
        return 1
    except BagError as error:
        print(f'error: {error}', file=sys.stderr)
        return 1
    print(summary.table())
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'process', help='point clouds and displacement tracks from a raw-frame bag (no ROS)',
        description='Read /radar/frames (and /radar/config) from IN_BAG, run imaging and/or '
                    'tracking, and write /radar/points, /radar/displacement, /radar/velocity '
                    'and /radar/target_range to OUT_BAG (written under a temporary name and '
                    'renamed when complete).')
    parser.add_argument('in_bag', metavar='IN_BAG', help='input rosbag2 bag (MCAP or sqlite3)')
    parser.add_argument('--out', required=True, metavar='OUT_BAG', help='output bag to create')
    parser.add_argument('--config', metavar='FILE',
                        help='radar configuration (file or preset) for bags without '
                             '/radar/config')
    parser.add_argument('--params', metavar='FILE',
                        help='YAML with imaging: and tracking: sections (ROS parameter files '
                             'accepted)')
    parser.add_argument('--track', action='store_true',
                        help='run displacement tracking (ETBF), automatic bin selection unless '
                             'the parameters give an initial range')
    parser.add_argument('--no-image', action='store_true', help='skip imaging')
    parser.add_argument('--plot', metavar='DIR', help='write pictures (PNG) into DIR')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                        help='output storage (default mcap)')
    parser.add_argument('--progress', action='store_true',
                        help='progress bar on stderr even when it is not a terminal')
    parser.add_argument('--truth', metavar='BAG',
                        help='copy the /radar/truth/* topics of BAG in too (and draw them)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace OUT_BAG if it exists')
    parser.set_defaults(func=run)
