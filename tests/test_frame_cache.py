"""The parsed-data cache: a file parsed once is read back equal; a changed file, a bad file, a
damaged entry and `off` each behave as without it."""
from __future__ import annotations

import os

import pandas as pd
import pytest

from vip.data import frame_cache, loaders
from vip.data.loaders import DataError

HEADER = "seconds,trialPhase,currentPosRoll,currentVelRoll,calculated_vel,joystickX,peopleName,peopleTrialKey"
KEY = "1_co_P13/12_600back_Block3_trial_012.csv"


def mars_file(tmp_path, n: int = 300, theta: float = 5.0):
    path = tmp_path / "data_all.csv"
    rows = [f"{i * 0.02:.2f},3,{theta + 0.01 * i:.2f},1.0,1.0,0.1,1_co_P13,{KEY}" for i in range(n)]
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "frames"
    monkeypatch.setenv(frame_cache.CACHE_ENV, str(root))
    monkeypatch.setattr(frame_cache, "MIN_BYTES", 0)
    parses = []
    parse = loaders._parse
    monkeypatch.setattr(loaders, "_parse", lambda *a: parses.append(a[0]) or parse(*a))
    return root, parses


def test_a_file_parsed_once_is_read_back_equal_without_parsing(tmp_path, cache):
    root, parses = cache
    path = mars_file(tmp_path)
    first = loaders.load(path)
    second = loaders.load(path)
    assert len(parses) == 1 and len(list(root.glob("*.feather"))) == 1
    pd.testing.assert_frame_equal(first, second, check_exact=True)
    assert isinstance(second["subject"].dtype, pd.CategoricalDtype)


def test_a_file_written_again_is_parsed_again_and_its_old_entry_deleted(tmp_path, cache):
    root, parses = cache
    path = mars_file(tmp_path)
    loaders.load(path)
    old = set(root.glob("*.feather"))
    mars_file(tmp_path, theta=7.0)
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))
    frame = loaders.load(path)
    assert len(parses) == 2 and frame["theta_rad"].iloc[0] == pytest.approx(7.0 * 3.141592653589793 / 180)
    new = set(root.glob("*.feather"))
    assert len(new) == 1 and not new & old


def test_the_same_file_read_with_proficiencies_has_an_entry_of_its_own(tmp_path, cache):
    root, parses = cache
    path = mars_file(tmp_path)
    prof = tmp_path / "overall_proficiency.csv"
    prof.write_text("ppt_id,overall_proficiency\nco_P13,Good\n")
    loaders.load(path)
    assert loaders.load(path, proficiency_path=prof)["proficiency"].astype(str).unique().tolist() == ["Good"]
    assert "proficiency" not in loaders.load(path)
    prof.write_text("ppt_id,overall_proficiency\nco_P13,Bad\n")
    os.utime(prof, ns=(prof.stat().st_atime_ns, prof.stat().st_mtime_ns + 10**9))
    assert loaders.load(path, proficiency_path=prof)["proficiency"].astype(str).unique().tolist() == ["Bad"]
    assert len(parses) == 3 and len(list(root.glob("*.feather"))) == 2


def test_a_bad_file_raises_as_without_the_cache_and_stores_nothing(tmp_path, cache):
    root, _ = cache
    path = mars_file(tmp_path)
    path.write_text(path.read_text().replace(",3,5.05,", ",2,5.05,"))
    with pytest.raises(DataError, match="row 7, column trialPhase"):
        loaders.load(path)
    assert not root.exists() or not list(root.glob("*"))


def test_a_damaged_entry_is_parsed_again(tmp_path, cache):
    root, parses = cache
    path = mars_file(tmp_path)
    want = loaders.load(path)
    (entry,) = root.glob("*.feather")
    entry.write_bytes(b"not arrow")
    pd.testing.assert_frame_equal(loaders.load(path), want, check_exact=True)
    assert len(parses) == 2 and entry.stat().st_size > 100


def test_off_and_small_files_are_never_cached(tmp_path, cache, monkeypatch):
    root, parses = cache
    path = mars_file(tmp_path)
    monkeypatch.setenv(frame_cache.CACHE_ENV, "off")
    loaders.load(path)
    loaders.load(path)
    monkeypatch.setenv(frame_cache.CACHE_ENV, str(root))
    monkeypatch.setattr(frame_cache, "MIN_BYTES", path.stat().st_size + 1)
    loaders.load(path)
    assert len(parses) == 3 and not root.exists()
