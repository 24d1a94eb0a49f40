"""Trajectory.sample on whole arrays gives, bit for bit, the numbers of calling the trajectory
at each time (the closed loop's reference samples must not change with the vectorisation)."""

from __future__ import annotations

import numpy as np
import pytest

from omni_mj.sim import references as refs

PATHS = {
    "circle": refs.circle(1.0, 0.5),
    "circle-offset": refs.circle(2.5, -1.3, (0.3, -0.1), 0.4),
    "figure8": refs.figure8(1.5, 0.7, (0.2, 0.1)),
    "line": refs.line((0.1, 0.2), (0.3, -0.2)),
    "square": refs.square(2.0, 0.5, (0.3, -0.1)),
}
HEADINGS = {
    "fixed": {"heading_mode": "fixed", "heading": 0.7},
    "spin": {"heading_mode": "spin", "heading": -0.3, "spin_rate": 0.9},
    "tangent": {"heading_mode": "tangent"},
}


@pytest.mark.parametrize("heading", HEADINGS, ids=str)
@pytest.mark.parametrize("name", PATHS, ids=str)
def test_sample_is_the_per_time_call_bit_for_bit(name: str, heading: str) -> None:
    trajectory = refs.Trajectory(name, PATHS[name], **HEADINGS[heading])
    rng = np.random.default_rng(7)
    for times in (np.cumsum(np.full(3000, 0.001)), rng.uniform(0.0, 3600.0, 500)):
        rows = [trajectory(float(t)) for t in times]
        got = trajectory.sample(times)
        for i, array in enumerate(got):
            want = np.array([r[i] for r in rows])
            assert array.shape == want.shape == (len(times), 3)
            assert array.tobytes() == want.tobytes()


def test_a_path_without_many_is_sampled_per_time() -> None:
    def path(t: float) -> refs.State:
        return np.array([t, 0.0]), np.array([1.0, 0.0]), np.zeros(2)

    trajectory = refs.Trajectory("custom", refs.Path(path, 0.0, 0.0))
    q, qd, qdd = trajectory.sample(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_array_equal(q, [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(qd, [[1.0, 0.0, 0.0]] * 3)
    np.testing.assert_array_equal(qdd, np.zeros((3, 3)))
