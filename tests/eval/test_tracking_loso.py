"""Leave-one-scenario-out evaluation of the Autoferry runner, on a small synthetic data set in
the Autoferry file layout (so that it runs in seconds)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from seawatch.config import ConfigError
from seawatch.datasets.autoferry import autoferry_tracking, list_scenarios, load_scenario
from seawatch.eval.tracking import apply_candidate, evaluate_loso, grid_candidates, run_scenario

GRID = {"tracker": {"confirm_hits": [1, 3]}}


def _write_scenario(folder, seed: int, clutter: float) -> None:
    """One target crossing at 2 m/s, lidar (id 1) at 2 Hz with Poisson clutter."""
    rng = np.random.default_rng(seed)
    folder.mkdir()
    dets, truth = [], []
    for k in range(80):
        t = 0.5 * k
        north, east = 20.0 + 2.0 * t, 40.0 - 0.5 * t
        truth.append([{"targetID": 1, "time": t, "position": [north, east]}])
        z = [[north + rng.normal(0, 1.5), east + rng.normal(0, 1.5)]] if rng.random() < 0.85 else []
        z += rng.uniform(-100, 100, (rng.poisson(clutter), 2)).tolist()
        meas = np.array(z).T.tolist() if z else []
        dets.append({"sensorID": 1, "time": t, "ownshipPosition": [0.0, 0.0], "measurement": meas})
    (folder / f"{folder.name}_detections.json").write_text(json.dumps(dets))
    (folder / f"{folder.name}_groundTruth.json").write_text(json.dumps(truth))


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    base = tmp_path_factory.mktemp("autoferry")
    for i, clutter in enumerate((0.2, 1.5, 0.5)):
        _write_scenario(base / f"scenario{i + 1}", seed=i, clutter=clutter)
    return base


def test_grid_candidates_are_every_combination():
    cands = grid_candidates({"tracker": {"confirm_hits": [2, 3]}, "fusion": {"max_track_misses": [0, 1, 2]}})
    assert len(cands) == 6
    assert {"tracker": {"confirm_hits": 3}, "fusion": {"max_track_misses": 1}} in cands


def test_apply_candidate_validates_the_fields():
    tracking, peer = apply_candidate(autoferry_tracking(), {"existence": {"birth_density": 1e-7},
                                                            "stonesoup": {"confirm_points": 2}})
    assert tracking.tracker.existence.birth_density == 1e-7
    assert peer == {"confirm_points": 2}
    with pytest.raises(ConfigError, match="confirm_window"):
        apply_candidate(autoferry_tracking(), {"tracker": {"confirm_hits": 9}})


def test_each_fold_uses_the_candidate_best_on_the_other_scenarios(root):
    rows = evaluate_loso(root, "phase_one", ["lidar"], grid=GRID)
    scenarios = [load_scenario(f) for f in list_scenarios(root)]
    scores = {}
    for c, cand in enumerate(grid_candidates(GRID)):
        tracking, _ = apply_candidate(autoferry_tracking(), cand)
        scores[c] = {s.name: run_scenario(s, ["lidar"], "phase_one", tracking=tracking)["gospa_mean"]
                     for s in scenarios}
    assert [r["scenario"] for r in rows] == [s.name for s in scenarios]
    for row in rows:
        others = [s.name for s in scenarios if s.name != row["scenario"]]
        best = min(scores, key=lambda c: np.mean([scores[c][n] for n in others]))
        assert row["chosen"] == grid_candidates(GRID)[best]
        assert row["loso_gospa_mean"] == pytest.approx(scores[best][row["scenario"]])
        in_sample = min(scores, key=lambda c: np.mean(list(scores[c].values())))
        assert row["in_sample_gospa_mean"] == pytest.approx(scores[in_sample][row["scenario"]])
        assert row["loso_gospa_mean"] >= min(scores[c][row["scenario"]] for c in scores)


def test_ipda_folds_estimate_on_the_other_scenarios_only(root, monkeypatch):
    import seawatch.eval.tracking as ev

    seen = []
    real = ev.fit_existence

    def spy(scenarios, tracking, sensors):
        seen.append(sorted(s.name for s in scenarios))
        return real(scenarios, tracking, sensors)

    monkeypatch.setattr(ev, "fit_existence", spy)
    rows = evaluate_loso(root, "ipda", ["lidar"], grid={"existence": {"confirm_existence": [0.5]}})
    names = sorted(r["scenario"] for r in rows)
    assert seen[0] == names  # in-sample: estimated on all
    for held, fold in zip([r["scenario"] for r in rows], seen[1:], strict=True):
        assert held not in fold and len(fold) == len(names) - 1
    assert all(np.isfinite(r["loso_gospa_mean"]) for r in rows)
