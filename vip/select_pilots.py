"""Pick the digital-twin pilots from the DL zoo, train the VIP twins, report their fidelity.

    python -m vip.select_pilots                         # everything below, quick budgets
    python -m vip.select_pilots profile=paper           # VIP twins / assistant at paper budgets
    python -m vip.select_pilots 'stages=[select]'       # only steps 1-3
    python -m vip.select_pilots data.vip.path=/real/vip_data_all.csv   # the files the twins train on

Every setting is in conf/select_pilots.yaml (`key=value` on the command line, `--help` lists
them); the work is the library vip.twins (choose, fit, fidelity, summary, stages), this module
only composes, checks and runs it. Steps (paper §4.2.1; REF chose the exemplars by hand, here the
rule is code):

1. Every MARS zoo model (`vip-dl-*-mars`, newest version that is not an assistant instance)
   flies solo: `n_trials` × `duration_s` trials in the `physics` (pyvip), the same seeded trials
   for every model. Features: the paper's Table 1 columns plus σ(ω) and μ|d| (crashes summed
   over the trials, the rest averaged).
2. k-means (k = 3, random_state 0) on the z-scored features. Clusters are labelled by the
   paper's rule: the cluster whose centroid oscillates most (σθ, μ|ω|, RMS ω) with the largest
   mean |d| is Bad, the one with the smallest values (small, intermittent actions) Good, the
   other Medium.
3. In each cluster, among the models trained on the matching subset (Good cluster → Good data,
   …), the exemplar is the one that best matches the group's synthetic people flown in the same
   physics — the framework's stand-in for "the VIP performance characterisation of that
   proficiency group": the smallest fidelity error (the largest relative difference over
   crashes, % destabilizing, mean |θ| and RMS ω, the acceptance criterion of a twin). The best
   `confirm_top` candidates are re-flown on `confirm_trials` trials at each of the `spreads` and
   re-ranked (three trials of a Good pilot hold ~5 crashes: ±45 % Poisson noise). If the cluster
   holds no model of the matching subset, or none within `tolerance` (±35 %) while one elsewhere
   is, the search widens to every model of that subset and the report says so. The exemplar's
   version gets the alias `<group>_mars`; the role model `vip-twin-<group>-mars` gets a version
   pointing at the same network, with the same alias (conf/pilot/<group>_mars.yaml). Zoo models
   fly as twins do: sampling their predictive distribution (vip.policies.dl, `stochastic`).
4. VIP twins: each selected architecture (arch, window, horizon) is retrained on the VIP data of
   `people_per_group` people of its group (`model.source=vip model.people_per_group=3`) →
   aliases `<group>_vip` on `vip-twin-<group>-vip`. Three people are ~18 min of data, so the
   training continues from the group's MARS twin (`model.init_from`) at that twin's rate
   (`model.sample_rate_hz`, the 200-Hz VIP rows decimated to 50 Hz) with a smaller learning rate
   (`vip_lr`). A warm start does not always carry over (a 0.3 s → 0.1 s recurrent twin can come
   out hovering), so when the VIP twin is not within `tolerance` of its people at any spread, the
   next confirmed MARS candidates of its group are warm-started in turn (`vip_candidates`) and
   the nearest wins.
5. The Good architecture is retrained on MARS Good data with seed + 1 as a newer version of its
   name (tag instance=assistant): the assistant config of that architecture then loads a network
   distinct from the pilot (alias `good_mars` stays on the zoo version).
6. Twin fidelity: each twin's solo metrics (`confirm_trials` trials) beside those of its group's
   synthetic people (`vip.data.synthetic`, the same people as in the generated files, the same
   trials each) in the same physics, the relative differences, the `tolerance` check and the
   Good < Medium < Bad ordering.

The link to the pilots is the twin card (vip.policies.twin_card): each role version carries
the network it points at and the sampling spread chosen with it, a typed value that the pilot
configs' `spread: null` reads (vip.policies.dl.dl_policy); a missing or invalid card is one line
naming the model and the field.

The solo flights run in `jobs` worker processes (default one per core, `vip.solo_flights`);
every flight is seeded by trial index, so the report does not depend on how many. Their networks
run on the cells' runtime (`inference`, conf/inference/default.yaml: ONNX Runtime by default), so
each twin is measured as the grid flies it.

Reports: outputs/reports/pilot_selection.md (+ pilot_features.csv), logged to an MLflow run.
"""
from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from vip.cli import fail, run_app
from vip.config import CONF_DIR, to_container
from vip.registry import ModelNotRegistered
from vip.twins.choose import NoZooModel
from vip.twins.stages import TRAIN_SECTIONS, Settings, from_config, run

PROG = "vip.select_pilots"
# The argparse flags of earlier versions → the config key that replaced each.
OLD_FLAGS = {"--profile": "profile", "--stages": "stages", "--physics": "physics", "--n-trials": "n_trials",
             "--confirm-trials": "confirm_trials", "--confirm-top": "confirm_top", "--spreads": "spreads",
             "--duration-s": "duration_s", "--seed": "seed", "--population-seed": "population_seed",
             "--people-per-group": "people_per_group", "--vip-candidates": "vip_candidates",
             "--vip-lr": "vip_lr", "--jobs": "jobs", "--report": "report", "-o": "train_overrides",
             "--override": "train_overrides"}


def validate(cfg) -> Settings:
    return from_config(to_container(cfg))


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="select_pilots")
def _hydra_main(cfg: DictConfig):
    try:
        run(validate(cfg))
    except (ModelNotRegistered, NoZooModel) as e:  # a missing model, pickled model or twin card: one line
        fail(PROG, str(e))


def old_flag_message(argv: list[str]) -> str | None:
    """For a flag of the earlier argparse interface: one line with the key=value that replaced it."""
    for i, a in enumerate(argv):
        flag, eq, value = a.partition("=")
        if flag not in OLD_FLAGS:
            continue
        value = value if eq else (argv[i + 1] if i + 1 < len(argv) else "...")
        key = OLD_FLAGS[flag]
        now = f"'{key}=[{value}]'" if key in ("stages", "spreads") else f"{key}={value}"  # lists now
        if key == "train_overrides":  # -o: a key of the selection's own groups, or one of vip.train's
            now = value if value.split(".", 1)[0] in TRAIN_SECTIONS else f"'train_overrides=[\"{value}\"]'"
        return f"{flag} is no longer an option: settings are key=value, here {now} (python -m {PROG} --help lists them)"
    return None


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    message = old_flag_message(argv)
    if message:
        fail(PROG, message)
    run_app(PROG, CONF_DIR, "select_pilots", _hydra_main, validate, argv)

if __name__ == "__main__":
    main()
