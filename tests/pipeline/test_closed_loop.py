"""Closed-loop missions (seawatch.pipeline.closed_loop): truth runs, summaries, GNSS error."""

import numpy as np

from seawatch.pipeline.closed_loop import run_mission


def test_truth_missions_close_the_loop_and_summary_is_json():
    import json

    from seawatch.pipeline.closed_loop import summarise, summary_json

    for mission in ("gate", "obstacle-field", "circling"):
        o = run_mission(mission, 4, "truth")
        assert o.success, (mission, o.reason)
        assert o.collisions == 0
        s = json.loads(json.dumps(summary_json(summarise(mission, "truth", [o]))))
        assert s["runs"] == 1 and s["success_rate"] == 1.0 and s["seeds"] == [4]
        assert abs(s["min_clearance_m"] - o.min_clearance_m) < 1e-9 and s["runs_detail"][0]["seed"] == 4


def test_run_many_rejects_bad_arguments():
    import pytest

    from seawatch.pipeline.closed_loop import run_many

    with pytest.raises(ValueError, match="unknown mission"):
        run_many("regatta", [0])
    with pytest.raises(ValueError, match="perception"):
        run_many("gate", [0], "radar")


def test_gnss_error_is_a_bounded_random_walk():

    from seawatch.pipeline.closed_loop import GnssError

    g = GnssError(0.5, 60.0, seed=1)
    e = np.array([g.step(0.1).copy() for _ in range(20000)])
    assert np.all(np.abs(np.diff(e, axis=0)) < 0.2)  # slowly varying (step sd 0.03 m)
    assert 0.1 < float(np.std(e)) < 1.5
    assert np.all(GnssError(0.0).step(0.1) == 0.0)
