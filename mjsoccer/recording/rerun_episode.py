"""Episodes as Rerun recordings (.rrd), and a reader that checks them.

`record_episode` writes one episode to its own `rr.RecordingStream` (nothing
global is touched) with a default blueprint. Every step is logged on two
timelines, ``step`` (sequence) and ``sim_time`` (seconds):

==========================  ==============================================
entity                      content
==========================  ==============================================
``meta``                    episode metadata, markdown (static)
``camera/image``            robot camera view, RGB
``camera/segmentation``     masks as class ids (``camera``'s annotation
                            context names ball, goal, enemy)
``state/index``             quantised state index (scalar)
``state/label``             readable state (text document)
``action/index``            action index (scalar)
``action/label``            readable action (text document)
``q/a0`` .. ``q/a8``        Q(state, a) per action (scalars)
``q/bar``                   the 9 Q-values of this step (bar chart)
``reward/step``             reward of the step (scalar)
``reward/return``           sum of rewards so far (scalar)
``events/<name>``           1 if the event happened this step, else 0
``log/events``              a text log entry for each event that happened
``field/outline``           field boundary and goal (static)
``field/<obj>/position``    current position of robot, ball, enemy
``field/<obj>/trajectory``  path travelled so far
``field/<obj>/heading``     facing direction (robot and enemy)
==========================  ==============================================

Rerun's 2-D views put +y down, so ``field/`` is logged as (x, -y): the goal
(+y in the field frame) is drawn at the top. Yaw is taken counter-clockwise
from +x.
"""

from __future__ import annotations

import math
import os
import pathlib
import re
import uuid
import warnings
from collections.abc import Iterable
from collections.abc import Mapping
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from mjsoccer.recording import frames
from mjsoccer.recording.video import temp_path_beside

APPLICATION_ID = "mjsoccer"
STEP_TIMELINE = "step"
SIM_TIME_TIMELINE = "sim_time"

# Field geometry, metres, field frame.
FIELD_HALF_SIZE_M = 1.0
GOAL_HALF_WIDTH_M = 0.25
GOAL_LINE_Y_M = 1.0
GOAL_DRAWN_DEPTH_M = 0.1  # Drawn only: the goal box behind the goal line.
VIEW_MARGIN_M = 0.15

# Drawing of the objects on the field view.
POSE_OBJECTS = ("robot", "ball", "enemy")
FIELD_COLOURS: Mapping[str, tuple[int, int, int]] = {
    "robot": (230, 230, 230),
    **frames.OBJECT_COLOURS,
}
FIELD_LINE_COLOUR = (120, 200, 120)
MARKER_RADII_M: Mapping[str, float] = {"robot": 0.08, "ball": 0.04,
                                       "enemy": 0.08}
HEADING_LENGTH_M = 0.15
HEADED_OBJECTS = ("robot", "enemy")
TRAJECTORY_RADIUS_M = 0.005
SEGMENTATION_OPACITY = 0.5

EVENT_LOG_LEVELS: Mapping[str, str] = {"collision": rr.TextLogLevel.WARN}
DEFAULT_EVENT_LOG_LEVEL = rr.TextLogLevel.INFO
_ENTITY_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


def _to_view(x: float, y: float) -> tuple[float, float]:
  """Field frame to the field view's frame (Rerun 2-D: +y down)."""
  return x, -y


def _field_outline() -> list[np.ndarray]:
  f, g = FIELD_HALF_SIZE_M, GOAL_HALF_WIDTH_M
  boundary = [(-f, -f), (f, -f), (f, f), (-f, f), (-f, -f)]
  goal_box = [(-g, GOAL_LINE_Y_M), (-g, GOAL_LINE_Y_M + GOAL_DRAWN_DEPTH_M),
              (g, GOAL_LINE_Y_M + GOAL_DRAWN_DEPTH_M), (g, GOAL_LINE_Y_M)]
  centre_line = [(-f, 0.0), (f, 0.0)]
  return [np.array([_to_view(*p) for p in strip], np.float32)
          for strip in (boundary, centre_line, goal_box)]


def default_blueprint() -> rrb.Blueprint:
  """Robot view | field and Q-values | text and time series."""
  extent = FIELD_HALF_SIZE_M + VIEW_MARGIN_M
  field_bounds = rrb.VisualBounds2D(
      x_range=[-extent, extent],
      y_range=[-extent - GOAL_DRAWN_DEPTH_M, extent])
  return rrb.Blueprint(
      rrb.Horizontal(
          rrb.Vertical(
              rrb.Spatial2DView(name="robot view + segmentation",
                                origin="camera"),
              rrb.Horizontal(
                  rrb.TextDocumentView(name="state", origin="state/label"),
                  rrb.TextDocumentView(name="action", origin="action/label"),
              ),
              row_shares=[3, 1],
          ),
          rrb.Vertical(
              rrb.Spatial2DView(name="field (top-down, goal up)",
                                origin="field", visual_bounds=field_bounds),
              rrb.BarChartView(name="Q-values now", origin="q/bar"),
              row_shares=[3, 2],
          ),
          rrb.Vertical(
              rrb.TimeSeriesView(name="Q-values", origin="q",
                                 contents=["+ $origin/**", "- $origin/bar"]),
              rrb.TimeSeriesView(name="reward", origin="reward"),
              rrb.TimeSeriesView(name="events", origin="events"),
              rrb.Tabs(
                  rrb.TextLogView(name="event log", origin="log"),
                  rrb.TextDocumentView(name="episode", origin="meta"),
                  rrb.TimeSeriesView(name="state / action index",
                                     contents=["state/index", "action/index"]),
              ),
          ),
          column_shares=[2, 2, 2],
      ),
      rrb.TimePanel(timeline=STEP_TIMELINE),
  )


def _metadata_markdown(recording_name: str, metadata: Mapping[str, Any]) -> str:
  lines = [f"# {recording_name}", "", "| key | value |", "| --- | --- |"]
  lines += [f"| {key} | {value} |" for key, value in metadata.items()]
  return "\n".join(lines) + "\n"


def _check_record(record: frames.StepRecord) -> None:
  q_values = np.asarray(record.q_values)
  if q_values.shape != (frames.NUM_ACTIONS,):
    raise ValueError(f"step {record.step}: q_values has shape "
                     f"{q_values.shape}; expected ({frames.NUM_ACTIONS},)")
  if not 0 <= record.action < frames.NUM_ACTIONS:
    raise ValueError(f"step {record.step}: action {record.action} out of "
                     f"range; expected 0 <= action < {frames.NUM_ACTIONS}")
  unknown = sorted(set(record.poses) - set(POSE_OBJECTS))
  if unknown:
    raise ValueError(f"step {record.step}: unknown pose name(s) {unknown}; "
                     f"choose from: {', '.join(POSE_OBJECTS)}")
  bad = [name for name in record.events if not _ENTITY_NAME.match(name)]
  if bad:
    raise ValueError(f"step {record.step}: event name(s) {bad} cannot be "
                     "entity paths; use letters, digits, '_' and '-'")


class _EpisodeLogger:
  """Logs the steps of one episode to a recording stream."""

  def __init__(self, stream: rr.RecordingStream,
               image_jpeg_quality: int | None) -> None:
    self._stream = stream
    self._jpeg_quality = image_jpeg_quality
    self._trajectories: dict[str, list[tuple[float, float]]] = {}
    self._return = 0.0

  def log_static(self, recording_name: str,
                 metadata: Mapping[str, Any]) -> None:
    log = self._stream.log
    log("meta", rr.TextDocument(_metadata_markdown(recording_name, metadata),
                                media_type=rr.MediaType.MARKDOWN), static=True)
    log("camera", rr.AnnotationContext(
        [rr.ClassDescription(info=rr.AnnotationInfo(
            id=frames.OBJECT_CLASS_IDS[name], label=name, color=colour))
         for name, colour in frames.OBJECT_COLOURS.items()]), static=True)
    for a in range(frames.NUM_ACTIONS):
      log(f"q/a{a}", rr.SeriesLines(names=f"a{a}"), static=True)
    log("field/outline", rr.LineStrips2D(_field_outline(),
                                         colors=FIELD_LINE_COLOUR),
        static=True)

  def log_step(self, record: frames.StepRecord) -> None:
    _check_record(record)
    stream, log = self._stream, self._stream.log
    stream.set_time(STEP_TIMELINE, sequence=int(record.step))
    stream.set_time(SIM_TIME_TIMELINE, duration=float(record.sim_time))

    image = rr.Image(record.image)
    if self._jpeg_quality is not None:
      image = image.compress(jpeg_quality=self._jpeg_quality)
    log("camera/image", image)
    log("camera/segmentation", rr.SegmentationImage(
        frames.class_id_image(record.masks, record.image.shape[:2]),
        opacity=SEGMENTATION_OPACITY))

    log("state/index", rr.Scalars(float(record.state)))
    log("state/label", rr.TextDocument(
        f"S^{record.state_space} state {record.state}\n\n{record.state_label}",
        media_type=rr.MediaType.MARKDOWN))
    log("action/index", rr.Scalars(float(record.action)))
    log("action/label", rr.TextDocument(
        f"action {record.action}\n\n{record.action_label}",
        media_type=rr.MediaType.MARKDOWN))

    q_values = np.asarray(record.q_values, np.float64)
    log("q/bar", rr.BarChart(q_values))
    for a, value in enumerate(q_values):
      log(f"q/a{a}", rr.Scalars(float(value)))

    self._return += float(record.reward)
    log("reward/step", rr.Scalars(float(record.reward)))
    log("reward/return", rr.Scalars(self._return))
    for name, happened in record.events.items():
      log(f"events/{name}", rr.Scalars(1.0 if happened else 0.0))
      if happened:
        log("log/events", rr.TextLog(
            f"step {record.step} (t={record.sim_time:.2f}s): {name}",
            level=EVENT_LOG_LEVELS.get(name, DEFAULT_EVENT_LOG_LEVEL)))

    for name, (x, y, yaw) in record.poses.items():
      position = _to_view(x, y)
      trajectory = self._trajectories.setdefault(name, [])
      trajectory.append(position)
      colour = FIELD_COLOURS[name]
      log(f"field/{name}/position", rr.Points2D(
          [position], radii=MARKER_RADII_M[name], colors=colour,
          labels=name))
      log(f"field/{name}/trajectory", rr.LineStrips2D(
          [np.array(trajectory, np.float32)], radii=TRAJECTORY_RADIUS_M,
          colors=colour))
      if name in HEADED_OBJECTS:
        heading = _to_view(HEADING_LENGTH_M * math.cos(yaw),
                           HEADING_LENGTH_M * math.sin(yaw))
        log(f"field/{name}/heading", rr.Arrows2D(
            origins=[position], vectors=[heading], colors=colour))


def record_episode(path: str | os.PathLike[str],
                   records: Iterable[frames.StepRecord], *,
                   recording_name: str,
                   metadata: Mapping[str, Any],
                   recording_id: str | None = None,
                   image_jpeg_quality: int | None = None) -> int:
  """Writes an episode to a Rerun .rrd file, atomically; returns the step count.

  Args:
    path: the .rrd file; its directory must exist. It is replaced only once
      the recording is complete; on an error it is left as it was.
    records: the episode's steps, in order; consumed once, as they come.
    recording_name: name shown in the viewer, e.g. "shoot q-learning seed 0
      ep 12".
    metadata: facts about the episode (method, seed, episode index,
      outcome, ...), shown as a table in the ``meta`` document.
    recording_id: Rerun recording id; a fresh random one by default.
    image_jpeg_quality: JPEG-compress the camera image at this quality
      (1-100) to shrink the file; None logs it losslessly.
  """
  path = pathlib.Path(path)
  if not path.parent.is_dir():
    raise FileNotFoundError(f"directory {path.parent} does not exist; create "
                            f"it before writing {path.name}")
  if image_jpeg_quality is not None and not 1 <= image_jpeg_quality <= 100:
    raise ValueError("image_jpeg_quality must be in [1, 100] or None; got "
                     f"{image_jpeg_quality}")
  stream = rr.RecordingStream(
      APPLICATION_ID, recording_id=recording_id or str(uuid.uuid4()),
      make_default=False, make_thread_default=False)
  if not stream.is_enabled():
    raise RuntimeError("Rerun logging is disabled, probably by RERUN=off in "
                       "the environment; unset RERUN to record episodes")
  stream.set_log_time_enabled(False)  # Timelines: step and sim_time only.
  temp_path = temp_path_beside(path)
  step_count = 0
  try:
    try:
      stream.save(temp_path, default_blueprint=default_blueprint())
      stream.send_recording_name(recording_name)
      logger = _EpisodeLogger(stream, image_jpeg_quality)
      logger.log_static(recording_name, metadata)
      for record in records:
        logger.log_step(record)
        step_count += 1
      stream.flush()
    finally:
      stream.disconnect()  # Closes the file sink, which writes its footer.
    if step_count == 0:
      raise ValueError(f"no steps were given for {path}; an episode needs at "
                       "least one")
    os.replace(temp_path, path)
  finally:
    temp_path.unlink(missing_ok=True)
  return step_count


def read_rrd_summary(path: str | os.PathLike[str]) -> dict[str, Any]:
  """Reads an .rrd file back and summarises its first recording.

  Returns a dict with ``application_id``, ``recording_id``,
  ``recording_count`` and ``blueprint_count`` (stores in the file),
  ``entity_paths`` (sorted, as Rerun writes them: "/camera/image"),
  ``entity_rows`` (rows per entity path), ``timelines``, ``num_chunks``,
  ``num_rows`` and ``has_footer`` (False for a file whose writer did not
  finish).

  Raises:
    FileNotFoundError: no file at `path`.
    ValueError: the file is not a readable Rerun recording.
  """
  path = pathlib.Path(path)
  if not path.is_file():
    raise FileNotFoundError(f"no file at {path}; record one with "
                            "mjsoccer.recording.record_episode")
  with warnings.catch_warnings():
    # A file without a footer warns; it is reported as has_footer instead.
    warnings.simplefilter("ignore")
    try:
      reader = RrdReader(path)
      recordings = reader.recordings()
      blueprints = reader.blueprints()
      if not recordings:
        raise ValueError("it holds no recording, only "
                         f"{len(blueprints)} blueprint(s)")
      chunks = reader.stream(store=recordings[0]).to_chunks()
      try:
        reader.store(store=recordings[0])
        has_footer = True
      except (RuntimeError, ValueError):
        has_footer = False
    except (RuntimeError, ValueError) as error:
      raise ValueError(f"{path} is not a readable Rerun .rrd recording: "
                       f"{error}; check that it was written by rerun-sdk "
                       f"{rr.__version__} and completely") from error
  entity_rows: dict[str, int] = {}
  timelines: set[str] = set()
  for chunk in chunks:
    entity_rows[chunk.entity_path] = (
        entity_rows.get(chunk.entity_path, 0) + chunk.num_rows)
    timelines.update(chunk.timeline_names)
  return {
      "application_id": recordings[0].application_id,
      "recording_id": recordings[0].recording_id,
      "recording_count": len(recordings),
      "blueprint_count": len(blueprints),
      "entity_paths": sorted(entity_rows),
      "entity_rows": entity_rows,
      "timelines": sorted(timelines),
      "num_chunks": len(chunks),
      "num_rows": sum(entity_rows.values()),
      "has_footer": has_footer,
  }
