"""Quick-size generation: the published layouts, determinism, round trip through the loaders."""
from __future__ import annotations

import filecmp
import subprocess
import sys

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from vip.data import generate, loaders, schema

CONF = str((__import__("pathlib").Path(__file__).parents[1] / "conf").resolve())


def quick_cfg(out_dir, seed=0, *overrides):
    with initialize_config_dir(config_dir=CONF, version_base=None):
        return compose("generate", overrides=["size=quick", f"seed={seed}", f"out_dir={out_dir}", *overrides])


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("gen")
    generate.generate(quick_cfg(out))
    return out


def test_files_have_the_published_layouts(quick):
    mars = quick / "mars" / "data_all.csv"
    assert loaders.read_header(mars) == list(schema.MARS.columns)
    assert loaders.read_header(quick / "vip" / "vip_data_all.csv") == list(schema.VIP.columns)
    frame = loaders.load(mars, proficiency_path=quick / "mars" / "overall_proficiency.csv")
    assert set(frame["phase"].unique()) <= set(schema.PHASES)
    assert (frame["phase"] == schema.PHASE_BALANCE).sum() == 6 * 2 * 20 * 50
    assert frame.groupby("subject", observed=True)["proficiency"].first().astype(str).to_dict() == {
        "ss_P1": "Medium", "im_P2": "Medium", "rr_P3": "Good", "rv_P7": "Good", "va_P9": "Bad", "xz_P11": "Bad"}
    raw = pd.read_csv(mars, nrows=5)
    assert raw["peopleName"].iloc[0] == "1_ss_P1/"
    assert raw["peopleTrialKey"].iloc[0] == "1_ss_P1/01_600back_Block1_trial_001.csv"


def test_crash_rows_are_followed_by_reset_rows(quick):
    frame = loaders.load(quick / "mars" / "data_all.csv")
    phase = frame["phase"].to_numpy()
    crash = (phase == schema.PHASE_CRASH).nonzero()[0]
    assert crash.size > 0
    assert (abs(frame["theta_rad"].to_numpy()[crash]) >= 1.0471975).all()
    assert (phase[crash + 1] == schema.PHASE_RESET).all()
    vip = loaders.load(quick / "vip" / "vip_data_all.csv", fmt="vip",
                       proficiency_path=quick / "vip" / "vip_overall_proficiency.csv")
    assert (vip["phase"] == schema.PHASE_BALANCE).groupby(vip["trial_key"], observed=True).sum().eq(2000).all()


def test_load_write_load_gives_identical_frames(quick, tmp_path):
    first = loaders.load(quick / "mars" / "data_all.csv")
    again = loaders.load(loaders.write(first, tmp_path / "data_all_radians.csv", "mars_radians"))
    pd.testing.assert_frame_equal(first, again, check_exact=True)
    vip = loaders.load(quick / "vip" / "vip_data_all.csv", fmt="vip")
    vip2 = loaders.load(loaders.write(vip, tmp_path / "vip.csv", "vip"), fmt="vip")
    pd.testing.assert_frame_equal(vip, vip2, check_exact=True)


def test_equal_seeds_give_identical_files(quick, tmp_path):
    generate.generate(quick_cfg(tmp_path / "a"))
    generate.generate(quick_cfg(tmp_path / "b", seed=1))
    for rel in ("mars/data_all.csv", "mars/overall_proficiency.csv", "vip/vip_data_all.csv"):
        assert filecmp.cmp(quick / rel, tmp_path / "a" / rel, shallow=False)
    assert not filecmp.cmp(quick / "mars/data_all.csv", tmp_path / "b/mars/data_all.csv", shallow=False)
    assert not list(tmp_path.rglob(".*.tmp"))


def test_the_mars_file_is_flown_on_the_rate_limited_device_unless_asked_otherwise(quick, tmp_path):
    default = quick_cfg(tmp_path / "default")
    assert default.mars_physics.accel_limit_rad_s2 > 0 and default.mars_physics.velocity_limit_rad_s > 0
    assert generate.MARS_PHYSICS.accel_limit_rad_s2 == default.mars_physics.accel_limit_rad_s2
    frame = loaders.load(quick / "mars/data_all.csv")
    assert frame["omega_rad_s"].abs().max() <= default.mars_physics.velocity_limit_rad_s + 1e-6
    cfg = quick_cfg(tmp_path, 0, "physics@mars_physics=mars")
    assert cfg.mars_physics.get("accel_limit_rad_s2", 0.0) == 0
    generate.generate(cfg)
    assert not filecmp.cmp(quick / "mars/data_all.csv", tmp_path / "mars/data_all.csv", shallow=False)
    assert filecmp.cmp(quick / "vip/vip_data_all.csv", tmp_path / "vip/vip_data_all.csv", shallow=False)
    unlimited = loaders.load(tmp_path / "mars/data_all.csv")
    assert unlimited["omega_rad_s"].abs().max() > default.mars_physics.velocity_limit_rad_s


def test_command_line_quick_run(tmp_path):
    """The command writes the quick population (its time against the 5-s budget:
    benchmarks/data_generation.py)."""
    r = subprocess.run([sys.executable, "-m", "vip.data.generate", "size=quick", f"out_dir={tmp_path}"],
                       cwd=tmp_path, capture_output=True, text=True)  # Hydra's run folder goes there too
    assert r.returncode == 0, r.stderr[-2000:]
    for rel in ("mars/data_all.csv", "mars/overall_proficiency.csv", "vip/vip_data_all.csv",
                "vip/vip_overall_proficiency.csv"):
        assert (tmp_path / rel).exists(), rel
    assert loaders.load_proficiency(tmp_path / "mars" / "overall_proficiency.csv").size == 6


@pytest.mark.parametrize("arg, expected", [
    ("size=bogus", "vip.data.generate: error: size='bogus' is invalid: expected one of full, quick"),
])
def test_a_bad_size_is_one_line_and_exit_2(tmp_path, arg, expected):  # a bad out_dir: tests/test_entry_points.py
    (tmp_path / "a_file").write_text("")
    file = tmp_path / "a_file"
    r = subprocess.run([sys.executable, "-m", "vip.data.generate", "size=quick", arg.format(file=file)],
                       cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip() == expected.format(file=file), r.stderr[-2000:]


def test_the_proficiency_command_names_a_missing_file_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "vip.data.proficiency", str(tmp_path / "none.csv"), "p.csv"],
                       cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip() == f"vip.data.proficiency: error: {tmp_path / 'none.csv'}: file not found"


def test_people_follow_the_real_ids():
    people = generate.mars_people()
    assert len(people) == 34
    assert [p.group for p in people].count("good") == 9 and [p.group for p in people].count("bad") == 8
    assert {p.ppt_id for p in people} >= {"ss_P1", "rv_P7", "rf_P8", "xz_P11", "co_P13", "ec_P34"}
    vip = {p.ppt_id: p.group for p in generate.vip_people()}
    assert len(vip) == 31 and vip["S19"] == "good" and vip["S3"] == "medium" and vip["S7"] == "bad"
