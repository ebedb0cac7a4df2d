"""Vision: camera images to the paper's quantised states (no simulator inside).

* `thresholds`: validated HSV colour ranges and their JSON files.
* `segmentation`: one boolean mask per object.
* `features`: each object's largest blob: centroid, area, box, goal edges.
* `quantise`: positions, angular sizes, goal orientation, lost/occluded memory.
* `pipeline`: `Perception`, image in, S^g / S^r / S^c states out;
  `BatchPerception`, feature batches of N scenes in, arrays of states out.
* `projection`: `Projector`, the features of N scenes from poses and shapes,
  without rendering (`camera_view`: the image's columns; `goal_raster`: the
  goal's face, sample by sample; `column_blobs`: blobs of column masks).
* `states`: the state spaces' layout and labels.
"""

from mjsoccer.perception.features import FeatureBatch
from mjsoccer.perception.features import GoalFeatureBatch
from mjsoccer.perception.features import GoalFeatures
from mjsoccer.perception.features import ObjectFeatureBatch
from mjsoccer.perception.features import ObjectFeatures
from mjsoccer.perception.features import SceneFeatures
from mjsoccer.perception.features import extract_features
from mjsoccer.perception.pipeline import BatchPercept
from mjsoccer.perception.pipeline import BatchPerception
from mjsoccer.perception.pipeline import Percept
from mjsoccer.perception.pipeline import Perception
from mjsoccer.perception.pipeline import PerceptionConfig
from mjsoccer.perception.quantise import ObjectMemory
from mjsoccer.perception.quantise import QuantiserConfig
from mjsoccer.perception.quantise import SceneMemory
from mjsoccer.perception.segmentation import Masks
from mjsoccer.perception.segmentation import segment
from mjsoccer.perception.states import N_STATES_C
from mjsoccer.perception.states import N_STATES_G
from mjsoccer.perception.states import N_STATES_PRODUCT
from mjsoccer.perception.states import N_STATES_R
from mjsoccer.perception.states import state_label
from mjsoccer.perception.thresholds import DEFAULT_THRESHOLDS
from mjsoccer.perception.thresholds import ColourThresholds
from mjsoccer.perception.thresholds import HSVRange
from mjsoccer.perception.thresholds import load_thresholds
from mjsoccer.perception.thresholds import save_thresholds
