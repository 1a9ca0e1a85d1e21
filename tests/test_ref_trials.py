"""REF trial CSV → engine log: states move one row back, initial and reset rows become flags."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from vip.data.loaders import DataError
from vip.data.ref_trials import REF_COLUMNS, REF_PHYSICS, read_ref_trial
from vip.sim.log import COLUMNS

# A built REF log: initial row, 3 frames (the third crashes at 61°), a reset row, 2 frames.
#          time  θ      ω      d     actor pilot assist destab prob trig
REF_ROWS = [
    (0.0,  10.0,   0.0,  0.0,  0, 0.0,  0.0, 0, 0.0, 0),
    (0.0,  11.0,  40.0,  0.5,  1, 0.5,  0.0, 1, 0.1, 0),
    (0.5,  30.0, 200.0,  0.8,  3, 0.1,  0.8, 1, 0.7, 1),
    (0.6,  61.0, 300.0,  1.0,  1, 1.0,  0.0, 1, 0.9, 0),
    (0.6,  -8.0,   0.0,  0.0,  0, 0.0,  0.0, 0, 1.0, 0),
    (0.7,  -9.0, -10.0, -0.2,  1, -0.2, 0.0, 1, 0.2, 0),
    (0.8, -12.0, -30.0,  0.3,  1, 0.3,  0.0, 0, 0.3, 0),
]


def write(tmp_path, rows, columns=REF_COLUMNS):
    path = tmp_path / "pendulum_only_trial_data.csv"
    pd.DataFrame(rows, columns=list(columns)).to_csv(path, index=False)
    return path


def test_rows_are_steps_with_the_state_before_them(tmp_path):
    f = read_ref_trial(write(tmp_path, REF_ROWS), trial=7)
    assert tuple(f.columns) == COLUMNS
    assert len(f) == 5  # frames only: 7 rows − initial − 1 reset
    assert list(f["theta_deg"]) == [10.0, 11.0, 30.0, -8.0, -9.0]  # initial, post states, reset state
    assert list(f["omega_deg_s"]) == [0.0, 40.0, 200.0, 0.0, -10.0]
    assert list(f["d"]) == [0.5, 0.8, 1.0, -0.2, 0.3]
    assert list(f["actor"]) == [1, 3, 1, 1, 1]
    assert list(f["assistant_action"]) == [0.0, 0.8, 0.0, 0.0, 0.0]
    assert list(f["destabilizing"]) == [True, True, True, True, False]
    assert list(f["triggered"]) == [False, True, False, False, False]
    assert list(f["reset"]) == [True, False, False, True, False]
    assert list(f["crash"]) == [False, False, True, False, False]
    assert (f["trial"] == 7).all() and list(f["step"]) == list(range(5))
    np.testing.assert_allclose(f["t_s"], np.arange(5) * REF_PHYSICS.dt_s)  # physics, not wall, time
    assert 61.0 not in set(f["theta_deg"]) and -12.0 not in set(f["theta_deg"])  # crash and end states


def test_bad_files_name_row_and_column(tmp_path):
    no_omega = write(tmp_path, [r[:2] + r[3:] for r in REF_ROWS], REF_COLUMNS[:2] + REF_COLUMNS[3:])
    with pytest.raises(DataError, match="column angular velocity"):
        read_ref_trial(no_omega)
    with pytest.raises(DataError, match="row 2.*initial row"):
        read_ref_trial(write(tmp_path, REF_ROWS[1:]))
    with pytest.raises(DataError, match="row 7.*reset row"):
        read_ref_trial(write(tmp_path, REF_ROWS[:5] + [REF_ROWS[4]] + REF_ROWS[5:]))


def test_ref_physics_is_pyvip_with_the_zero_input_drift():
    assert REF_PHYSICS.zero_input_drift_rad == 0.01
    assert REF_PHYSICS.joystick_gain_rad_s2 * REF_PHYSICS.dt_s == pytest.approx(0.1)  # 0.1 rad/s per frame
