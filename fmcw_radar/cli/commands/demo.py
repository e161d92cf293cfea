"""``fmcw-radar demo --out DIR [--duration 10]``: the pipeline on the simulator (``make demo``).

The ROS pipeline, as a robot runs it, for about ``--duration`` seconds:

1. ``fmcw-radar record`` records ``/radar/*`` into ``DIR/recorded`` (MCAP);
2. ``imaging_node`` and ``tracking_node`` start in namespace ``/radar``;
3. ``driver_node`` (simulator source, the default scenario ``demo_room_60ghz``: two people
   walking, one seated and breathing, clutter and coupling) publishes ``/radar/frames``,
   ``/radar/config`` and the ground truth;
4. everything is stopped with SIGINT (then SIGTERM / SIGKILL if it hangs), recorder last, and
   the recorded bag is processed offline (``process --track --plot``) into ``DIR/processed``
   and the pictures ``DIR/plots/*.png``;
5. a summary (targets found vs truth, displacement tracked vs truth, topic rates, latencies)
   is printed and written to ``DIR/summary.txt``.

Every node runs as ``python -m fmcw_radar.nodes.<node>`` from the source tree (no colcon
needed), with ROS discovery kept on this machine and a private ``ROS_DOMAIN_ID`` unless one is
set. When rclpy or the nodes are missing, or the live run records nothing, the demo falls back
to ``simulate -> process -> plots`` on the same scenario and says so in the summary.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmcw_radar.core.config import ConfigError
from fmcw_radar.core.device.settings import DEFAULT_SCENARIO

#: The demo scene is the default scenario of driver_node and radar_sim.launch.py
#: (config/scenarios/demo_room_60ghz.yaml): two people walking, one seated and breathing.
SCENARIO = DEFAULT_SCENARIO
NAMESPACE = '/radar'
NODES = ('driver_node', 'imaging_node', 'tracking_node')
RECORDED_TOPICS = ('/radar/frames', '/radar/config', '/radar/points', '/radar/displacement',
                   '/radar/velocity', '/radar/target_range', '/radar/truth/targets',
                   '/radar/truth/chirp_ranges', '/radar/truth/chirp_velocities',
                   '/diagnostics')
#: What the demo writes into DIR (removed first when present, nothing else is touched).
OUTPUTS = ('recorded', 'truth', 'processed', 'simulated', 'plots', 'logs', 'summary.txt',
           'scenario.yaml')
#: Seconds given to the nodes to come up before the driver starts, and to stop cleanly.
STARTUP_S = 2.0
STOP_TIMEOUT_S = 10.0


def repo_root() -> Path:
    return Path(__file__).resolve().parents[3]


def write_scene(out: Path) -> Path:
    """Copy the demo scenario (validated) to ``DIR/scenario.yaml`` and return the copy."""
    from fmcw_radar.core.simulation import load_scenario, scenario_path

    source = scenario_path(SCENARIO)
    load_scenario(source)
    path = out / 'scenario.yaml'
    shutil.copyfile(source, path)
    return path


def ros_unavailable_reason() -> str | None:
    """Why the ROS pipeline cannot run here (None when it can)."""
    if importlib.util.find_spec('rclpy') is None:
        return 'rclpy is not installed'
    for module in [f'fmcw_radar.nodes.{node}' for node in NODES] + \
            ['fmcw_radar.cli.commands.record']:
        if importlib.util.find_spec(module) is None:
            return f'{module} is not available'
    return None


@dataclass
class ManagedProcess:
    """A child process with its log file."""

    name: str
    process: subprocess.Popen[bytes]
    log_path: Path
    log: Any

    def alive(self) -> bool:
        return self.process.poll() is None


@dataclass
class ProcessGroup:
    """Children started by the demo, stopped in reverse order (or as asked) whatever happens."""

    log_dir: Path
    env: dict[str, str]
    children: list[ManagedProcess] = field(default_factory=list)

    def start(self, name: str, command: list[str]) -> ManagedProcess:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f'{name}.log'
        log = log_path.open('wb')
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, env=self.env, cwd=repo_root(),
                                   start_new_session=True)
        child = ManagedProcess(name, process, log_path, log)
        self.children.append(child)
        with (self.log_dir / 'pids.txt').open('a') as pids:
            pids.write(f'{process.pid} {name}\n')
        return child

    def stop(self, child: ManagedProcess, timeout_s: float = STOP_TIMEOUT_S) -> int | None:
        """SIGINT (a clean shutdown: the recorder closes its bag), then SIGTERM, then SIGKILL."""
        for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 3.0),
                            (signal.SIGKILL, 3.0)):
            if not child.alive():
                break
            try:
                child.process.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                child.process.wait(timeout=wait_s)
            except subprocess.TimeoutExpired:
                continue
        child.log.close()
        return child.process.poll()

    def stop_all(self) -> None:
        for child in reversed(self.children):
            self.stop(child)


def demo_environment() -> dict[str, str]:
    """The children's environment: source tree on the path, ROS discovery on this machine."""
    env = dict(os.environ)
    root = str(repo_root())
    env['PYTHONPATH'] = os.pathsep.join([root] + [p for p in env.get('PYTHONPATH', '')
                                                  .split(os.pathsep) if p and p != root])
    env['PYTHONUNBUFFERED'] = '1'
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                   'LOCALHOST') or 'LOCALHOST'
    if 'ROS_DOMAIN_ID' not in env:
        env['ROS_DOMAIN_ID'] = str(random.Random(os.getpid()).randint(100, 200))
    return env


def node_command(node: str, parameters: dict[str, Any]) -> list[str]:
    """``python -m fmcw_radar.nodes.<node> --ros-args -r __ns:=/radar -p k:=v ...``."""
    command = [sys.executable, '-m', f'fmcw_radar.nodes.{node}', '--ros-args',
               '-r', f'__ns:={NAMESPACE}']
    for key, value in parameters.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        command += ['-p', f'{key}:={text}']
    return command


def driver_parameters(scenario_path: Path) -> dict[str, Any]:
    """Parameters of driver_node for the simulator source (it streams until stopped)."""
    return {'source': 'simulator', 'simulator.scenario': str(scenario_path)}


def run_live(out: Path, scenario_path: Path, duration_s: float, group: ProcessGroup,
             notes: list[str]) -> Path | None:
    """Run the ROS pipeline; return the recorded bag (None when nothing usable came out)."""
    recorded = out / 'recorded'
    recorder = group.start('record', [sys.executable, '-m', 'fmcw_radar', 'record', '--out',
                                      str(recorded), *RECORDED_TOPICS])
    # As the launch files do: 60 GHz frames (884 kB) exceed Fast DDS's shared-memory segment,
    # and a best-effort subscription then loses many of them (docs/ros-interface.md, QoS).
    reliable = {'qos.subscriber.reliability': 'reliable'}
    imaging = group.start('imaging_node', node_command('imaging_node', reliable))
    tracking = group.start('tracking_node', node_command('tracking_node', reliable))
    time.sleep(STARTUP_S)
    driver = group.start('driver_node', node_command('driver_node',
                                                     driver_parameters(scenario_path)))
    deadline = time.monotonic() + duration_s + STARTUP_S
    while time.monotonic() < deadline:
        if not all(child.alive() for child in (recorder, imaging, tracking, driver)):
            break
        time.sleep(0.1)
    # Stop the source first, the consumers next (they finish the frames they hold), the
    # recorder last so that it keeps everything they published.
    group.stop(driver)
    time.sleep(0.5)
    for child in (imaging, tracking):
        group.stop(child)
    time.sleep(0.3)
    group.stop(recorder)
    clean = (0, -signal.SIGINT, 130)
    notes += [f'{child.name} exited with status {child.process.returncode} '
              f'(log: {child.log_path})'
              for child in (driver, imaging, tracking, recorder)
              if child.process.returncode not in clean]
    if not (recorded / 'metadata.yaml').is_file():
        notes.append(f'the recorder left no complete bag (log: {recorder.log_path})')
        return None
    return recorded


def write_live_truth(recorded: Path, scenario_path: Path, out_bag: Path,
                     search_frames: int = 200, max_lost: int = 20) -> int:
    """Ground truth of the recorded frames, stamped like them, into ``out_bag``.

    The driver streams ``Simulator.frame(0), frame(1), ...`` stamped with its own clock, and
    the recorder may miss some. The simulator is deterministic per index, so each recorded
    frame is identified by comparing its samples with the simulated frames (exactly equal,
    float32): the first among the scenario's first ``search_frames``, each later one among the
    ``max_lost`` frames after its predecessor. Returns the number of frames described.

    Raises
    ------
    ConfigError
        When a recorded frame is not one of the scenario's.
    """
    import dataclasses

    import numpy as np

    from fmcw_radar.core.io import BagWriter, read_frames
    from fmcw_radar.core.io.truth import write_truth
    from fmcw_radar.core.simulation import Simulator, load_scenario

    simulator = Simulator(load_scenario(scenario_path))
    previous = -1
    written = 0
    with BagWriter(out_bag) as bag:
        for position, frame in read_frames(recorded):
            window = search_frames if previous < 0 else max_lost
            index = next((i for i in range(previous + 1, previous + 1 + window)
                          if np.array_equal(simulator.frame(i).samples, frame.samples)), None)
            if index is None:
                raise ConfigError(f'{recorded} frame {position}', 'samples',
                                  f'one of the demo scenario frames {previous + 1} .. '
                                  f'{previous + window}')
            write_truth(bag, dataclasses.replace(simulator.truth(index),
                                                 stamp_ns=frame.stamp_ns))
            previous = index
            written += 1
    return written


def run_offline(out: Path, scenario_path: Path, duration_s: float) -> Path:
    """``simulate`` the demo scenario into ``DIR/simulated``; return the bag."""
    from fmcw_radar.core.io.simulated import write_simulated_bag
    from fmcw_radar.core.simulation import Simulator, load_scenario

    simulator = Simulator(load_scenario(scenario_path))
    frames = max(1, int(round(duration_s / simulator.config.frame_period_s)))
    bag = out / 'simulated'
    write_simulated_bag(simulator, bag, storage='mcap', num_frames=frames)
    return bag


def _target_lines(clouds: dict[int, Any], truths: list[Any], names: list[str]) -> list[str]:
    import numpy as np

    from fmcw_radar.core.offline import evaluate

    lines = []
    for match in evaluate.match_targets(clouds, truths):
        name = names[match.target_id] if match.target_id < len(names) else ''
        lines.append(f'    target {match.target_id} {name}: found in {match.found}/'
                     f'{match.frames} frames ({100 * match.found_fraction:.0f} %), median '
                     f'error range {match.range_error_m * 100:.1f} cm, azimuth '
                     f'{np.degrees(match.azimuth_error_rad):.2f} deg, elevation '
                     f'{np.degrees(match.elevation_error_rad):.2f} deg')
    points = [cloud.size for cloud in clouds.values()]
    if points:
        lines.append(f'    points per frame: mean {np.mean(points):.1f}, max {max(points)}')
    return lines


def _track_lines(tracks: dict[int, Any], truths: list[Any], config: Any,
                 velocity_window_s: float) -> list[str]:
    from fmcw_radar.core.offline import evaluate

    lines = []
    for track_id, track in sorted(tracks.items()):
        error = evaluate.motion_error(track, truths, config.chirp_start_times_s,
                                      velocity_window_s=velocity_window_s) \
            if truths and config is not None else None
        text = (f'    track {track_id}: {track.times_s.size} samples over '
                f'{track.times_s[-1] - track.times_s[0]:.2f} s from range '
                f'{track.range_m[0]:.3f} m, moved '
                f'{(track.displacement_m[-1] - track.displacement_m[0]) * 1e3:+.3f} mm')
        if error is not None:
            velocity = 'n/a (track shorter than the window)' \
                if error.max_velocity_error_mps != error.max_velocity_error_mps \
                else f'{error.max_velocity_error_mps * 1e3:.2f} mm/s'
            text += (f' (truth {error.true_span_m * 1e3:+.3f} mm, target {error.target_id}); '
                     f'max error {error.max_displacement_error_m * 1e3:.3f} mm, '
                     f'max velocity error {velocity}')
        lines.append(text)
    return lines or ['    (no valid track)']


def summarize(mode: str, source_bag: Path, processed: Path, process_summary: Any,
              notes: list[str], live: bool) -> str:
    """The demo's summary text: targets vs truth, displacement vs truth, rates, latencies.

    For a live run both the nodes' outputs (recorded) and the offline processing of the
    recorded frames are compared with the truth: the offline figures show the algorithms, the
    live ones what the nodes delivered on this machine (frames dropped under load included).
    """
    import numpy as np

    from fmcw_radar.core.io import BagReader
    from fmcw_radar.core.offline import evaluate
    from fmcw_radar.core.simulation import load_scenario
    from fmcw_radar.core.tracking import TrackingParams

    names = [target.name for target in load_scenario(SCENARIO).targets]
    window_s = TrackingParams().velocity_window_s
    with BagReader(source_bag) as reader:
        config = reader.config()
        topics = set(reader.topics)
    truths = evaluate.truth_frames(processed)   # process copied the truth in
    lines = [f'fmcw_radar demo: {mode}', '',
             'targets found (a point within 0.15 m and 4 deg of the truth, per frame):']
    sources = [('offline process', processed)]
    if live:
        sources.insert(0, ('live imaging_node', source_bag))
    for label, bag in sources:
        if bag == source_bag and '/radar/points' not in topics:
            lines.append(f'  {label}: no point clouds recorded')
            continue
        clouds = evaluate.read_points(bag)
        lines.append(f'  {label} ({len(clouds)} clouds):')
        lines += _target_lines(clouds, truths, names) if truths else ['    (no truth)']
    lines += ['', f'displacement tracked (automatic bin selection; velocity over '
                  f'{window_s:g} s against the truth over the same window):']
    for label, bag in sources:
        label = label.replace('imaging_node', 'tracking_node')
        if bag == source_bag and '/radar/displacement' not in topics:
            lines.append(f'  {label}: no displacement recorded')
            continue
        lines.append(f'  {label}:')
        lines += _track_lines(evaluate.read_tracks(bag), truths, config, window_s)
    lines += ['', 'topic rates' + (' and latencies (receive time at the recorder - '
                                   'acquisition stamp):' if live else ':')]
    for topic, stat in sorted(evaluate.topic_stats(source_bag if live else processed).items()):
        text = f'  {topic:<30} {stat.count:>7} messages {stat.rate_hz:8.1f} Hz'
        if live and stat.latency_s is not None and stat.latency_s.size:
            text += (f'   latency median {np.median(stat.latency_s) * 1e3:6.1f} ms, '
                     f'p95 {np.percentile(stat.latency_s, 95) * 1e3:6.1f} ms')
        lines.append(text)
    lines += ['', 'offline processing (fmcw-radar process --track --plot):',
              *('  ' + row for row in process_summary.table().splitlines())]
    if notes:
        lines += ['', 'notes:', *('  ' + note for note in notes)]
    return '\n'.join(lines)


def run(args: argparse.Namespace) -> int:
    from fmcw_radar.core.io import BagError
    from fmcw_radar.core.offline.process import ProcessOptions, process_bag

    if not 0.5 <= args.duration <= 600:
        raise ConfigError('--duration', args.duration, 'between 0.5 and 600 seconds')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in OUTPUTS:
        target = out / name
        for path in (target, target.with_name(target.name + '.partial')):
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()
    scenario_path = write_scene(out)
    notes: list[str] = []
    reason = 'offline mode requested' if args.offline else ros_unavailable_reason()
    source_bag: Path | None = None
    truth_bag: Path | None = None
    if reason is None:
        group = ProcessGroup(out / 'logs', demo_environment())
        started = time.monotonic()
        try:
            print(f'demo: running driver_node, imaging_node, tracking_node and record for '
                  f'{args.duration:g} s (ROS_DOMAIN_ID={group.env["ROS_DOMAIN_ID"]})',
                  file=sys.stderr)
            source_bag = run_live(out, scenario_path, args.duration, group, notes)
        finally:
            group.stop_all()
        if source_bag is not None:
            notes.append(f'live run took {time.monotonic() - started:.1f} s; node logs in '
                         f'{out / "logs"}')
            try:
                write_live_truth(source_bag, scenario_path, out / 'truth')
                truth_bag = out / 'truth'
            except (BagError, ConfigError) as error:
                notes.append(f'no ground truth for the live run: {error}')
        else:
            reason = 'the live ROS pipeline produced no usable bag'
    live = source_bag is not None
    if source_bag is None:
        print(f'demo: ROS pipeline not used ({reason}); simulate -> process -> plots',
              file=sys.stderr)
        notes.append(f'fallback: simulate -> process -> plots, because {reason}')
        source_bag = run_offline(out, scenario_path, args.duration)
    mode = ('ROS pipeline: driver_node (simulator) -> imaging_node, tracking_node -> record'
            if live else 'offline fallback: simulate -> process')
    summary = process_bag(source_bag, out / 'processed', options=ProcessOptions(
        track=True, plot_dir=out / 'plots', truth_bag=truth_bag))
    text = summarize(f'{mode}, scenario {SCENARIO}', source_bag, out / 'processed', summary,
                     notes, live)
    (out / 'summary.txt').write_text(text + '\n')
    print(text)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'demo', help='run the pipeline on the simulator; leave a bag, pictures and a summary',
        description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True, metavar='DIR', help='output folder')
    parser.add_argument('--duration', type=float, default=10.0, metavar='S',
                        help='seconds of simulated radar (default 10)')
    parser.add_argument('--offline', action='store_true',
                        help='skip the ROS nodes: simulate -> process -> plots')
    parser.set_defaults(func=run)
