"""File contracts: every malformed case is one line naming file, row and column; round trips."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from vip.data import loaders, schema
from vip.data.loaders import DataError

HEADER = "seconds,trialPhase,currentPosRoll,currentVelRoll,calculated_vel,joystickX,peopleName,peopleTrialKey"
KEY_A = "1_co_P13/12_600back_Block3_trial_012.csv"
KEY_B = "2_rf_P8/03_600back_Block1_trial_003.csv"


def good_rows() -> list[str]:
    return [
        f"0.00,1,5.0,0.0,0.0,0.0,1_co_P13,{KEY_A}",
        f"0.02,3,5.5,25.0,25.0,-0.5,1_co_P13,{KEY_A}",
        f"0.04,3,61.0,30.0,27.5,0.25,1_co_P13,{KEY_A}",
        f"0.06,4,61.0,30.0,0.0,0.0,1_co_P13,{KEY_A}",
        f"0.00,3,-2.0,-10.0,0.0,0.1,2_rf_P8/,{KEY_B}",
        f"0.02,3,-2.2,-12.0,-10.0,0.2,2_rf_P8/,{KEY_B}",
    ]


def write(tmp_path, rows, header=HEADER, name="data_all.csv"):
    path = tmp_path / name
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def error_of(path, **kw) -> str:
    with pytest.raises(DataError) as exc:
        loaders.load(path, **kw)
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_valid_mars_file_becomes_tidy_frame(tmp_path):
    frame = loaders.load(write(tmp_path, good_rows()))
    assert list(frame.columns) == list(schema.TIDY_COLUMNS)
    assert frame["subject"].astype(str).tolist() == ["co_P13"] * 4 + ["rf_P8"] * 2
    assert frame["day"].tolist() == [1, 1, 1, 1, 2, 2]
    assert frame["trial"].tolist() == [12, 12, 12, 12, 3, 3]
    assert frame["phase"].tolist() == [1, 3, 3, 4, 3, 3]
    np.testing.assert_allclose(frame["theta_rad"], np.radians([5.0, 5.5, 61.0, 61.0, -2.0, -2.2]))
    np.testing.assert_allclose(frame["omega_rad_s"].iloc[1], np.radians(25.0))
    # joystick sign flipped into the VIP convention
    assert frame["d"].tolist() == [0.0, 0.5, -0.25, 0.0, -0.1, -0.2]


@pytest.mark.parametrize("column", ["seconds", "joystickX", "peopleTrialKey"])
def test_missing_column(tmp_path, column):
    cols = HEADER.split(",")
    i = cols.index(column)
    rows = [",".join(c for j, c in enumerate(r.split(",")) if j != i) for r in good_rows()]
    path = write(tmp_path, rows, header=",".join(c for c in cols if c != column))
    msg = error_of(path)
    assert str(path) in msg and "row 1" in msg and f"column {column}" in msg and "missing column" in msg


def test_non_numeric_value(tmp_path):
    rows = good_rows()
    rows[2] = rows[2].replace("61.0,30.0", "61.0,fast", 1)
    path = write(tmp_path, rows)
    msg = error_of(path)
    assert f"{path}: row 4, column currentVelRoll: non-numeric value 'fast'" == msg


def test_nan_value(tmp_path):
    rows = good_rows()
    rows[4] = rows[4].replace("-2.0,-10.0", "nan,-10.0")
    msg = error_of(write(tmp_path, rows))
    assert "row 6, column currentPosRoll" in msg and "NaN" in msg


def test_empty_cell_is_missing_value(tmp_path):
    rows = good_rows()
    rows[0] = rows[0].replace("0.00,1,", "0.00,,")
    msg = error_of(write(tmp_path, rows))
    assert "row 2, column trialPhase" in msg


def test_unknown_trial_phase(tmp_path):
    rows = good_rows()
    rows[1] = rows[1].replace("0.02,3,", "0.02,2,")
    msg = error_of(write(tmp_path, rows))
    assert "row 3, column trialPhase: unknown trialPhase 2" in msg


def test_time_going_backwards_inside_a_trial(tmp_path):
    rows = good_rows()
    rows[2] = rows[2].replace("0.04,", "0.01,")
    msg = error_of(write(tmp_path, rows))
    assert "row 4, column seconds" in msg and "backwards" in msg and KEY_A in msg


def test_new_trial_may_restart_time(tmp_path):
    frame = loaders.load(write(tmp_path, good_rows()))  # KEY_B starts again at 0.00
    assert frame["t_s"].tolist()[4] == 0.0


def test_bad_people_name(tmp_path):
    rows = good_rows()
    rows[4] = rows[4].replace("2_rf_P8/", "rf_P8")
    msg = error_of(write(tmp_path, rows))
    assert "row 6, column peopleName" in msg


def test_subject_missing_from_proficiency_file(tmp_path):
    path = write(tmp_path, good_rows())
    prof = tmp_path / "overall_proficiency.csv"
    prof.write_text("ppt_id,overall_proficiency\nco_P13,Good\n")
    msg = error_of(path, proficiency_path=prof)
    assert f"{path}: row 6, column peopleName" in msg and "rf_P8" in msg and str(prof) in msg


def test_proficiency_file_contract(tmp_path):
    prof = tmp_path / "p.csv"
    prof.write_text("ppt_id,overall_proficiency\nco_P13,Good\nrf_P8,Great\n")
    with pytest.raises(DataError, match=r"row 3, column overall_proficiency"):
        loaders.load_proficiency(prof)
    prof.write_text("ppt_id,level\nco_P13,Good\n")
    with pytest.raises(DataError, match=r"row 1, column overall_proficiency"):
        loaders.load_proficiency(prof)


def test_proficiency_column_attached(tmp_path):
    path = write(tmp_path, good_rows())
    prof = tmp_path / "overall_proficiency.csv"
    prof.write_text("ppt_id,overall_proficiency\nco_P13,Good\nrf_P8,Bad\n")
    frame = loaders.load(path, proficiency_path=prof)
    assert frame["proficiency"].astype(str).tolist() == ["Good"] * 4 + ["Bad"] * 2


def test_radians_variant_and_vip_sign(tmp_path):
    header = ",".join(schema.MARS_RADIANS.columns)
    rows = [f"0.0,3,0.1,0.2,0.5,1_co_P13,{KEY_A}"]
    mars = loaders.load(write(tmp_path, rows, header=header, name="r.csv"))
    assert mars["theta_rad"].tolist() == [0.1] and mars["d"].tolist() == [-0.5]
    vip = loaders.load(write(tmp_path, ["0.0,3,0.1,0.2,0.5,S26,S26_T8"], header=header, name="v.csv"), fmt="vip")
    assert vip["subject"].astype(str).tolist() == ["S26"] and vip["trial"].tolist() == [8]
    assert vip["d"].tolist() == [0.5]


def test_write_back_round_trip_is_exact_in_radians(tmp_path):
    frame = loaders.load(write(tmp_path, good_rows()))
    out = loaders.write(frame, tmp_path / "back.csv", "mars_radians")
    again = loaders.load(out)
    pd.testing.assert_frame_equal(frame, again, check_exact=True)
    assert not list(tmp_path.glob(".*.tmp"))


def test_write_back_in_degrees_keeps_names_and_keys(tmp_path):
    frame = loaders.load(write(tmp_path, good_rows()))
    out = loaders.write(frame, tmp_path / "back.csv", "mars")
    text = out.read_text().splitlines()
    assert text[0] == HEADER
    assert text[5].endswith(f",2_rf_P8/,{KEY_B}")
    pd.testing.assert_frame_equal(frame, loaders.load(out), check_exact=False, rtol=1e-14)


def test_names_follow_the_real_patterns():
    key = schema.mars_trial_key(1, "ss_P1", 12)
    assert key == "1_ss_P1/12_600back_Block3_trial_012.csv"
    assert schema.mars_people_name(key) == "1_ss_P1/"
    assert schema.mars_people_name(schema.mars_trial_key(2, "co_P13", 1)) == "2_co_P13"
    assert schema.parse_mars_name("2_rf_P8/") == ("rf_P8", 2)
    assert schema.parse_mars_trial(key) == 12
    assert schema.vip_trial_key("S26", 8) == "S26_T8"


# --- files read in several blocks ----------------------------------------------------------------

def long_rows(n: int = 400) -> list[str]:
    """One trial of n rows (~60 bytes each): many blocks of `small_blocks`."""
    return [f"{i * 0.02:.2f},3,5.0,0.0,0.0,0.1,1_co_P13,{KEY_A}" for i in range(n)]


@pytest.fixture
def small_blocks(monkeypatch):
    monkeypatch.setattr(loaders, "BLOCK_BYTES", 1024)


def test_a_file_read_in_many_blocks_equals_one_read_at_once(tmp_path, small_blocks):
    rows = long_rows() + [r.replace("1_co_P13", "2_rf_P8/").replace(KEY_A, KEY_B) for r in long_rows(100)]
    path = write(tmp_path, rows)
    many = loaders.load(path)
    loaders.BLOCK_BYTES = 16 << 20
    pd.testing.assert_frame_equal(many, loaders.load(path), check_exact=True)
    assert len(many) == 500 and many["subject"].astype(str).tolist()[-1] == "rf_P8"


BAD_ROWS = {
    "non_numeric": (lambda r: r.replace(",5.0,", ",abc,"), "column currentPosRoll: non-numeric value 'abc'"),
    "nan": (lambda r: r.replace(",5.0,", ",nan,"), "column currentPosRoll: missing value"),
    "empty_number": (lambda r: r.replace(",5.0,", ",,"), "column currentPosRoll: missing value"),
    "phase": (lambda r: r.replace(",3,", ",2,", 1), "column trialPhase: unknown trialPhase 2"),
    "people_name": (lambda r: r.replace("1_co_P13,", "co_P13,"), "column peopleName: 'co_P13' is not"),
    "empty_people_name": (lambda r: r.replace("1_co_P13,", ","), "column peopleName: empty value"),
    "empty_trial_key": (lambda r: r.replace(KEY_A, ""), "column peopleTrialKey: empty value"),
    "trial_key": (lambda r: r.replace(KEY_A, "nokey"), "column peopleTrialKey: 'nokey' has no trial number"),
    "too_few_fields": (lambda r: r.rsplit(",", 1)[0], "expected 8 fields, got 7"),
    "too_many_fields": (lambda r: r + ",extra", "expected 8 fields, got 9"),
}


@pytest.mark.parametrize("kind", sorted(BAD_ROWS))
def test_a_malformed_row_in_a_later_block_is_reported_at_its_line(tmp_path, small_blocks, kind):
    change, problem = BAD_ROWS[kind]
    rows = long_rows()
    rows[300] = change(rows[300])                                  # file line 302, block ~18
    rows.insert(100, "")                                           # an empty line before it: line 303
    path = write(tmp_path, rows)
    msg = error_of(path)
    assert msg.startswith(f"{path}: row 303") and problem in msg, msg


def test_time_going_backwards_at_every_place_around_block_boundaries(tmp_path, small_blocks):
    for i in range(280, 320):                                      # spans several 1-KB block boundaries
        rows = long_rows()
        rows[i] = rows[i].replace(f"{i * 0.02:.2f},", "0.01,", 1)
        msg = error_of(write(tmp_path, rows))
        assert f"row {i + 2}, column seconds" in msg and "backwards" in msg, (i, msg)


def test_subject_missing_from_proficiency_file_after_an_empty_line(tmp_path):
    rows = good_rows()
    rows.insert(2, "")
    prof = tmp_path / "overall_proficiency.csv"
    prof.write_text("ppt_id,overall_proficiency\nco_P13,Good\n")
    msg = error_of(write(tmp_path, rows), proficiency_path=prof)
    assert "row 7, column peopleName" in msg and "rf_P8" in msg
