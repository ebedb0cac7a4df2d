"""The orbit read through a memory design: the proxy table and its fitting."""

import numpy as np
import pytest

from mjsoccer.baselines import memory_proxy
from mjsoccer.baselines import state_policy
from mjsoccer.perception import memory
from mjsoccer.perception import states


def test_each_counted_state_takes_its_most_counted_action_and_the_rest_the_memoryless_one():
  design = memory.get_design("clock")
  counts = np.zeros((states.N_STATES_G * design.size, 9))
  counts[5, 3], counts[5, 7] = 2, 5  # State 5 = paper state 2, memory 1.
  counts[6, 1] = 1
  table = memory_proxy.proxy_table(design, counts)
  memoryless = state_policy.memoryless_table()
  assert table[5] == 7 and table[6] == 1
  uncounted = np.setdiff1d(np.arange(len(table)), [5, 6])
  assert (table[uncounted] == memoryless[uncounted // design.size]).all()
  q = memory_proxy.proxy_q(table)
  assert q.shape == (638, 9) and (q.argmax(axis=1) == table).all() and (q.sum(axis=1) == 1).all()


@pytest.mark.slow
def test_the_fit_counts_only_won_trials_in_the_designs_states():
  design = memory.get_design("clock_near")
  counts, fit = memory_proxy.orbit_counts(design, trials=6)
  again, _ = memory_proxy.orbit_counts(design, trials=6)
  # The seeded placements: the orbit wins 2 of the 6, whose 1210 control steps are counted.
  assert (fit["fit_trials"], fit["fit_goals"], fit["states_met"]) == (6, 2, 88)
  assert (counts == again).all()  # Seeded placements: the same fit.
  assert counts.shape == (638, 9) and counts.sum() == 1210
  assert fit["states_met"] == int((counts.sum(axis=1) > 0).sum())
