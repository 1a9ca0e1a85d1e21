"""A sweep's cells composed from their parts are the cells Hydra composes whole (vip.compose_by_parts),
and where the parts do not combine exactly the cells are composed whole."""
import textwrap

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from vip import compose_by_parts
from vip.cli import preflight
from vip.config import ConfigError, to_container, validate
from vip.run import CONF_DIR


def _resolved(cfg):
    return repr(to_container(cfg))  # repr: the keys' order too


def _compose(conf_dir, cells):
    """(cells by parts, the number of cells Hydra composed for them, the cells composed whole)."""
    composed = []

    def whole(cs):
        composed.extend(cs)
        return [(compose(config_name="config", overrides=c, return_hydra_config=True), None) for c in cs]

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir), version_base="1.3"):
        by_parts = compose_by_parts.compose_cells(cells, whole)
        each = [compose(config_name="config", overrides=c) for c in cells]
    return by_parts, len(composed), each


def test_the_study_cells_by_parts_equal_their_whole_composes():
    pilots, assistants, rules = ["good_mars", "med_vip", "bad_mars"], ["none", "sac", "mlp_g_0.2", "rnn_g_0.2"], ["ref_60", "lagged_0.4"]
    cells = [["experiment=digital_twins", "trial.n_trials=3", f"pilot={p}", f"assistant={a}", f"response={r}",
              "pilots=null", "assistants=null", "responses=null"] for p in pilots for a in assistants for r in rules]
    by_parts, n_composed, each = _compose(CONF_DIR, cells)
    # the reference, the other 2 pilots, 3 assistants and 1 rule, and the check cell: 8 composes for 24 cells
    assert n_composed == 1 + 2 + 3 + 1 + 1
    for (cfg, msg), ref in zip(by_parts, each):
        assert msg is None and isinstance(cfg, dict) and "hydra" not in cfg
        assert _resolved(cfg) == _resolved(ref)


def _conf(tmp_path, files: dict[str, str]):
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return tmp_path


GROUPS = {"config.yaml": "defaults:\n  - a: one\n  - b: one\n  - _self_\nx: 1\n",
          **{f"a/{o}.yaml": f"v: {i}\n" for i, o in enumerate(["one", "two", "three"])},
          **{f"b/{o}.yaml": f"w: {i}\n" for i, o in enumerate(["one", "two", "three"])}}
CELLS = [[f"a={a}", f"b={b}", "x=2"] for a in ("one", "two", "three") for b in ("one", "two", "three")]


def test_options_of_a_toy_config_by_parts(tmp_path):
    by_parts, n_composed, each = _compose(_conf(tmp_path, GROUPS), CELLS)
    assert n_composed == 1 + 2 + 2 + 1
    assert [_resolved(c) for c, _ in by_parts] == [_resolved(c) for c in each]


def test_a_part_holding_an_interpolation_resolves_in_the_cell(tmp_path):
    # b's options set a top-level leaf, two of them as an interpolation into a's part: it must
    # resolve in each cell's own context, not in the context of the option's compose
    files = {**GROUPS, "b/one.yaml": "# @package _global_\nb:\n  w: 0\ny: 7\n",
             **{f"b/{o}.yaml": f"# @package _global_\nb:\n  w: {i}\ny: ${{a.v}}\n" for i, o in [(1, "two"), (2, "three")]}}
    by_parts, n_composed, each = _compose(_conf(tmp_path, files), CELLS)
    assert n_composed == 1 + 2 + 2 + 1  # by parts, the check passed
    assert [c["y"] for c, _ in by_parts] == [7, 0, 0, 7, 1, 1, 7, 2, 2]
    assert [_resolved(c) for c, _ in by_parts] == [_resolved(c) for c in each]


def test_an_option_writing_into_another_axis_part_is_composed_whole(tmp_path):
    files = {**GROUPS, "b/two.yaml": "# @package _global_\nb:\n  w: 2\na:\n  v: 9\n"}  # b=two also sets a.v
    by_parts, n_composed, each = _compose(_conf(tmp_path, files), CELLS)
    assert n_composed == 6 + len(CELLS)  # the parts overlap: every cell composed whole
    assert [_resolved(c) for c, _ in by_parts] == [_resolved(c) for c in each]


def test_options_that_do_not_combine_independently_are_composed_whole(tmp_path):
    # the primary config picks c by both choices; c differs from c/one_one only for (two, two)
    files = {"config.yaml": "defaults:\n  - a: one\n  - b: one\n  - c: ${a}_${b}\n  - _self_\n",
             "a/one.yaml": "v: 1\n", "a/two.yaml": "v: 2\n", "b/one.yaml": "w: 1\n", "b/two.yaml": "w: 2\n",
             **{f"c/{o}.yaml": "z: 0\n" for o in ("one_one", "one_two", "two_one")}, "c/two_two.yaml": "z: 1\n"}
    cells = [[f"a={a}", f"b={b}"] for a in ("one", "two") for b in ("one", "two")] * 2
    by_parts, n_composed, each = _compose(_conf(tmp_path, files), cells)
    assert n_composed == 4 + len(cells)  # the check cell (two, two) is not the assembled one
    assert [c["c"]["z"] for c, _ in by_parts] == [0, 0, 0, 1] * 2
    assert [_resolved(c) for c, _ in by_parts] == [_resolved(c) for c in each]


def test_an_option_adding_a_top_level_key_is_composed_whole(tmp_path):
    files = {**GROUPS, "b/two.yaml": "# @package _global_\nb:\n  w: 2\nextra: 1\n"}  # the keys' order would differ
    by_parts, n_composed, each = _compose(_conf(tmp_path, files), CELLS)
    assert n_composed == 6 + len(CELLS)
    assert [_resolved(c) for c, _ in by_parts] == [_resolved(c) for c in each]


def test_a_repeated_key_is_composed_whole(tmp_path):
    cells = [[*c, "x=3"] for c in CELLS]  # x twice: the order decides, so no parts
    _, n_composed, _ = _compose(_conf(tmp_path, GROUPS), cells)
    assert n_composed == len(cells)


def test_a_cell_that_does_not_compose_is_named_as_before():
    argv = ["pilots=[pd,human_good,human_med,human_bad]", "assistants=[none,pd,bogus]"]  # 12 cells
    with pytest.raises(ConfigError, match="pilots entry 'pd', assistants entry 'bogus'"):
        preflight(CONF_DIR, "config", argv, validate)
    assert preflight(CONF_DIR, "config", ["pilots=[pd,human_good,human_med,human_bad]", "assistants=[none,pd]"],
                     validate) == 8
