"""rosbag2 bags of raw frames (rosbags, ROS 2 Jazzy types), messages, and vendor importers."""

from fmcw_radar.core.io.bag import (
    QOS_DEFAULT,
    QOS_LATCHED,
    TOPIC_CONFIG,
    TOPIC_FRAMES,
    TOPIC_TRUTH_CHIRP_RANGES,
    TOPIC_TRUTH_TARGETS,
    BagDamageError,
    BagError,
    BagReader,
    BagWriter,
    qos_profile,
    read_frames,
    remove_bag,
    staging_path,
)
from fmcw_radar.core.io.messages import MessageError
from fmcw_radar.core.io.truth import (
    TOPIC_TRUTH_CHIRP_VELOCITIES,
    TRUTH_TARGET_DTYPE,
    BagTruth,
    read_truth,
    write_truth,
)

__all__ = [
    'QOS_DEFAULT',
    'QOS_LATCHED',
    'TOPIC_CONFIG',
    'TOPIC_FRAMES',
    'TOPIC_TRUTH_CHIRP_RANGES',
    'TOPIC_TRUTH_CHIRP_VELOCITIES',
    'TOPIC_TRUTH_TARGETS',
    'TRUTH_TARGET_DTYPE',
    'BagDamageError',
    'BagError',
    'BagReader',
    'BagTruth',
    'BagWriter',
    'MessageError',
    'qos_profile',
    'read_frames',
    'read_truth',
    'remove_bag',
    'staging_path',
    'write_truth',
]
