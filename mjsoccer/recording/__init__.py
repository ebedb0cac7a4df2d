"""Recording episodes: Rerun .rrd files and H.264 MP4 videos.

The training loop builds one `StepRecord` per control step and hands the
episode's records to `record_episode` (Rerun) and/or `write_episode_video`
(MP4). Both write atomically and are off unless called.
"""

from mjsoccer.recording.frames import StepRecord
from mjsoccer.recording.frames import segmentation_overlay
from mjsoccer.recording.frames import side_by_side
from mjsoccer.recording.frames import video_frame
from mjsoccer.recording.rerun_episode import default_blueprint
from mjsoccer.recording.rerun_episode import read_rrd_summary
from mjsoccer.recording.rerun_episode import record_episode
from mjsoccer.recording.video import VideoWriter
from mjsoccer.recording.video import write_episode_video

__all__ = [
    "StepRecord",
    "VideoWriter",
    "default_blueprint",
    "read_rrd_summary",
    "record_episode",
    "segmentation_overlay",
    "side_by_side",
    "video_frame",
    "write_episode_video",
]
