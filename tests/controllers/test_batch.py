"""Batch laws: a row of a batch is the per-row controller, bit for bit, whatever the other rows.

Every built-in law runs N rows with different gains (and variants) on different inputs; each
row's voltages, diagnostics and adaptive state must equal those of the per-row controller (the
same law with N = 1) fed that row's inputs alone — the property that makes a sweep cell run in a
batch give the same numbers as the cell run alone. A per-row plugin controller is batched by a
loop over its rows (:class:`RowwiseBatch`).
"""

from __future__ import annotations

import numpy as np
import pytest

from omni_mj.controllers import (
    CTC,
    CTCGains,
    Measurement,
    Reference,
    RowwiseBatch,
    make_batch,
    make_controller,
    make_law,
)
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

P = Params.table1()
DT = 1e-3
ROW_GAINS = {
    "spac": [
        {},
        {"K": 50.0, "gamma": 30.0},
        {"feedforward": True, "boundary_layer": 0.05},
        {"leakage": 0.01, "phi0": 4.0},
    ],
    "tsmc": [
        {},
        {"reaching_free": True},
        {"anti_windup": True, "boundary_layer": 0.1},
        {"K": 20.0, "k_sw": 0.0},
    ],
    "rbf_smc": [{}, {"Gamma": 30.0}, {"boundary_layer": 0.2}],
    "ctc": [{}, {"Kp": 25.0, "Kd": 10.0}],
    "pid_ff": [{}, {"Ki": 0.0}, {"anti_windup": False, "Kp": 900.0}],
    "lqr": [{}, {"Q_e": (1e4, 400.0, 900.0), "Q_edot": 0.0}],
    # one row's weights differ in x and y: its QP is in world axes (matrices updated)
    "mpc": [{}, {"horizon": 5, "solve_every": 2}, {"Q_e": (1e4, 2e4, 1e4), "R": 0.5}],
}


def _inputs(rng: np.random.Generator, n: int, scale: float = 0.3) -> tuple[np.ndarray, ...]:
    q, qdot, q_d, qdot_d, qddot_d = (rng.normal(0, scale, (n, 3)) for _ in range(5))
    return q, qdot, rng.normal(0, 3, (n, 4)), q_d, qdot_d, qddot_d


@pytest.mark.parametrize("name", sorted(ROW_GAINS))
def test_each_row_of_a_batch_is_the_controller_alone(name: str) -> None:
    gains = ROW_GAINS[name]
    n = len(gains)
    # rows with different nominal models: plant-like parameters differ per cell
    nominals = [make_nominal("derived", P, back_emf=i % 2 == 1) for i in range(n)]
    law = make_batch(name, nominals, DT, gains)
    alone = [make_controller(name, m, DT, g) for m, g in zip(nominals, gains, strict=True)]
    rng = np.random.default_rng(11)
    saturated = []
    for k in range(40):
        q, qdot, wheel, q_d, qdot_d, qddot_d = _inputs(rng, n, 0.3 if k % 2 else 0.003)
        voltage = law.step(k * DT, q, qdot, wheel, q_d, qdot_d, qddot_d)
        for i, ctl in enumerate(alone):
            out = ctl.compute(
                k * DT,
                Measurement(q[i], qdot[i], wheel[i]),
                Reference(q_d[i], qdot_d[i], qddot_d[i]),
            )
            np.testing.assert_array_equal(voltage[i], out.voltage)
            assert set(law.diagnostics) == set(out.diagnostics)
            for key, value in out.diagnostics.items():
                np.testing.assert_array_equal(law.diagnostics[key][i], value, err_msg=key)
        saturated.append(law.allocation.saturated.copy())
    assert np.any(saturated) and not np.all(saturated)  # both branches of the clip were taken


def test_a_shared_reference_of_shape_3_is_every_rows() -> None:
    nominal = make_nominal("derived", P)
    law = make_batch("spac", [nominal] * 3, DT, [{}] * 3)
    rng = np.random.default_rng(2)
    q, qdot, wheel, q_d, qdot_d, qddot_d = _inputs(rng, 3)
    shared = law.step(0.0, q, qdot, wheel, q_d[0], qdot_d[0], qddot_d[0]).copy()
    law.reset()
    tiled = law.step(0.0, q, qdot, wheel, *(np.tile(r[0], (3, 1)) for r in (q_d, qdot_d, qddot_d)))
    np.testing.assert_array_equal(shared, tiled)


def test_reset_restores_every_row() -> None:
    nominal = make_nominal("derived", P)
    law = make_batch("spac", [nominal] * 2, DT, [{"phi0": 1.0}, {"phi0": 2.0}])
    rng = np.random.default_rng(3)
    for k in range(5):
        law.step(k * DT, *_inputs(rng, 2))
    assert np.all(law.phi_hat > [1.0, 2.0])
    law.reset()
    np.testing.assert_array_equal(law.phi_hat, [1.0, 2.0])


class PlainCTC(CTC):
    """A controller the way a plugin writes one: per row, through ``output``."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        e, edot = ref.q - meas.q, ref.qdot - meas.qdot
        s = edot + (self._kp / self._kd) * e
        T = np.asarray(self.nominal.inverse(meas.q, meas.qdot, ref.qddot + self._kd * s))
        return self.output(meas, e, edot, s, T, {"c": 1.5})

    def __init__(self, nominal, dt, gains=None):  # type: ignore[no-untyped-def]
        super().__init__(nominal, dt, gains)
        self._kp, self._kd = np.array(self.gains.Kp), np.array(self.gains.Kd)


def test_a_per_row_plugin_is_batched_by_a_loop_over_its_rows() -> None:
    nominal = make_nominal("derived", P)
    rows = RowwiseBatch([PlainCTC(nominal, DT), PlainCTC(nominal, DT)])
    law = make_batch("ctc", [nominal] * 2, DT, [{}, {}])
    rng = np.random.default_rng(4)
    for k in range(5):
        inputs = _inputs(rng, 2)
        # the compiled law sums the same products in another order: a few ulps of the largest
        v_rows, v_law = rows.step(k * DT, *inputs).copy(), law.step(k * DT, *inputs)
        np.testing.assert_allclose(v_rows, v_law, rtol=0, atol=1e-13 * np.abs(v_law).max())
        T = law.diagnostics["T"]
        np.testing.assert_allclose(rows.diagnostics["T"], T, rtol=0, atol=1e-13 * np.abs(T).max())
    np.testing.assert_array_equal(rows.diagnostics["c"], [1.5, 1.5])
    assert rows.scalar_diagnostics == ("c",)


def test_rows_need_one_nominal_and_one_gains_each() -> None:
    nominal = make_nominal("derived", P)
    with pytest.raises(ValueError, match="one nominal model and one gains per row, got 2 and 1"):
        make_batch("ctc", [nominal] * 2, DT, [{}])


def test_a_subclass_of_a_built_in_that_overrides_compute_runs_row_by_row() -> None:
    nominal = make_nominal("derived", P)
    law = make_law(PlainCTC, [nominal] * 2, DT, [CTCGains()] * 2)
    assert isinstance(law, RowwiseBatch)
    assert not isinstance(make_law(CTC, [nominal], DT, [CTCGains()]), RowwiseBatch)
