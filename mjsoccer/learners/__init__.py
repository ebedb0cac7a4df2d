"""Tabular Q-learning, exploration, held actions, Q-table files, coordination.

* `q_learning`: eqs. 4-5 (goal-directed) and 7-9 (reflexive), for a batch of holds.
* `exploration`: Boltzmann selection (eq. 6) and temperature schedules.
* `holding`: actions held until the state changes, and their discounting.
* `qtable_io`: self-describing, validated ``.npz`` Q-table files.
* `coordination`: the registry of coordination methods (eqs. 10-12).
"""

from mjsoccer.learners.coordination import COORDINATIONS
from mjsoccer.learners.coordination import CoordinatedPolicy
from mjsoccer.learners.coordination import CoordinationSpec
from mjsoccer.learners.coordination import LearnConfig
from mjsoccer.learners.coordination import ScratchConfig
from mjsoccer.learners.coordination import SwitchRule
from mjsoccer.learners.coordination import TablePolicy
from mjsoccer.learners.coordination import get_coordination
from mjsoccer.learners.coordination import learn_initial_table
from mjsoccer.learners.coordination import summed_table
from mjsoccer.learners.exploration import TemperatureSchedule
from mjsoccer.learners.exploration import boltzmann_action
from mjsoccer.learners.exploration import boltzmann_probabilities
from mjsoccer.learners.exploration import reflexive_boltzmann_action
from mjsoccer.learners.holding import ActionHold
from mjsoccer.learners.holding import HeldAction
from mjsoccer.learners.holding import bootstrap_factor
from mjsoccer.learners.holding import hold_return
from mjsoccer.learners.q_learning import N_ACTIONS
from mjsoccer.learners.q_learning import greedy_action
from mjsoccer.learners.q_learning import reflexive_learning_action
from mjsoccer.learners.qtable_io import LoadedQTable
from mjsoccer.learners.qtable_io import QTableError
from mjsoccer.learners.qtable_io import load_qtable
from mjsoccer.learners.qtable_io import save_qtable
