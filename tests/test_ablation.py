"""The ablation's variants are valid runs, and its table pools seeds with Wilson intervals."""

import json

import pytest

from mjsoccer.studies import ablation


@pytest.mark.parametrize("name", sorted(ablation.VARIANTS))
def test_every_variant_is_a_valid_training_configuration(name, tmp_path):
  args = ablation.train_args(ablation.AblationArgs(work=str(tmp_path)), name, seed=3)
  assert args.seeds == (3,)
  for field, value in ablation.VARIANTS[name].overrides.items():
    assert getattr(args, field) == value


def test_unknown_variants_are_refused_with_the_choices():
  with pytest.raises(ValueError, match="unknown variant.*choose from: default"):
    ablation.AblationArgs(variants=("magic",))


def test_the_table_pools_seeds():
  rows = [dict(variant="default", seed=s, steps=300_000,
               random=dict(goals=g, trials=200), easy=dict(goals=e, trials=200))
          for s, g, e in ((0, 2, 60), (1, 0, 40))]
  table = ablation.render_table(ablation.AblationArgs(), {"default": rows})
  assert "300,000 x 2 seeds" in table
  assert "| 0.5 [" in table and "| 25.0 [" in table  # 2/400 and 100/400.


@pytest.mark.slow
def test_a_smoke_run_learns_tests_and_reports_apart_from_its_runs(tmp_path):
  report = tmp_path / "report"
  assert ablation.main(["--work", str(tmp_path / "work"), "--out", str(report),
                        "--variants", "default", "--qg-steps", "600", "--test-trials", "2",
                        "--workers", "1"]) == 0
  [row] = json.loads((report / "results.json").read_text())["results"]["default"]
  assert row["steps"] == 600 and row["random"]["trials"] == row["easy"]["trials"] == 2
  assert (report / "ablation.md").read_text() == (tmp_path / "work" / "ablation.md").read_text()
  assert (tmp_path / "work" / "default" / "qtables" / "qg_seed0.npz").exists()
