"""The pilot selection's stages, run in order on typed settings (conf/select_pilots.yaml).

select     the MARS twins: the zoo flies solo, k-means, exemplars confirmed (vip.twins.choose)
           → role versions `vip-twin-<group>-mars@<group>_mars` with their twin cards
twins      the VIP twins: warm-started from the MARS candidates, the spread nearest the people
           (vip.twins.fit) → `vip-twin-<group>-vip@<group>_vip`
assistant  the Good architecture retrained on MARS Good data (seed + 1), tagged instance=assistant
fidelity   each registered twin beside its group's synthetic people (vip.twins.fidelity)

Then the Markdown summary (vip.twins.summary; without `select`, from the previous run's
pilot_features.csv) and a run `select_pilots` in the store's experiment holding it.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import mlflow
import pandas as pd

from vip import registry, tracking
from vip.config import ConfigError, inference_settings, physics_params
from vip.mlflow_names import Model, Tag
from vip.models.threads import one_torch_thread
from vip.policies.inference import Inference
from vip.policies.twin_card import card_of_version, twin_card
from vip.sim.physics import PhysicsParams
from vip.solo_flights import SoloFlights
from vip.training.job import PROFILES
from vip.twins.choose import ZOO_COMMAND, Choice, NoZooModel, confirm, select, zoo_row, zoo_versions
from vip.twins.fidelity import (FIDELITY, GROUPS, SUBSET_OF_GROUP, TwinFidelity, fidelity_error,
                                synthetic_people, twin_fidelity)
from vip.twins.fit import (Trained, ZooNetwork, best_spread, mark_assistant_instance, model_overrides,
                           pick_vip_twin, point_role, train, vip_twin_overrides, vip_twin_sources)
from vip.twins import resume
from vip.twins.summary import Summary, write_report

STAGES = ("select", "twins", "assistant", "fidelity")
TRAIN_SECTIONS = ("physics", "data", "tracking")  # handed to every vip.train run as they are here


@dataclass(frozen=True)
class Settings:
    """The selection's settings, checked (`from_config`); the defaults are conf/select_pilots.yaml's."""

    profile: str                     # training budgets of the models it trains (and their alias)
    stages: tuple[str, ...]
    physics_name: str
    physics: PhysicsParams
    n_trials: int                    # solo trials per zoo model for the clustering
    confirm_trials: int              # solo trials of confirmations, VIP twins and the fidelity report
    confirm_top: int                 # candidates per group re-flown
    spreads: tuple[float, ...]       # sampling spreads tried (SD scale, ≥ 0)
    duration_s: float                # of each solo trial
    seed: int                        # trial seed of the flights and training seed
    population_seed: int             # of the generated synthetic population
    people_per_group: int            # VIP people a VIP twin is trained on
    vip_candidates: int              # MARS candidates a VIP twin may be warm-started from
    vip_lr: float                    # learning rate of the VIP twins
    tolerance: float                 # a twin passes within ± this relative difference of its people
    jobs: int                        # worker processes of the solo flights (the numbers do not depend on it)
    force: bool                      # fly and train again even if a selection with these inputs is FINISHED
    report: Path
    tracking: dict
    inference: Inference             # the runtime the solo flights evaluate the networks on (the cells')
    train_sections: dict             # TRAIN_SECTIONS of the config, for vip.train
    train_overrides: tuple[str, ...]  # extra vip.train overrides of every model it trains


def _whole(c: dict, key: str, low: int) -> int:
    v = c.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise ConfigError(f"{key}={v!r} is invalid: expected a whole number ≥ {low}")
    return v


def _flag(c: dict, key: str) -> bool:
    v = c.get(key)
    if not isinstance(v, bool):
        raise ConfigError(f"{key}={v!r} is invalid: expected true or false")
    return v


def _number(c: dict, key: str, expected: str, ok) -> float:
    v = c.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not ok(v):
        raise ConfigError(f"{key}={v!r} is invalid: expected {expected}")
    return float(v)


def from_config(c: dict) -> Settings:
    """Settings from the resolved config; ConfigError (one line naming the key) if a value is invalid."""
    if c.get("profile") not in PROFILES:
        raise ConfigError(f"profile={c.get('profile')!r} is invalid: expected one of {', '.join(PROFILES)}")
    stages = c.get("stages")
    if not isinstance(stages, list) or not stages or any(x not in STAGES for x in stages):
        raise ConfigError(f"stages={stages!r} is invalid: expected a non-empty list of {', '.join(STAGES)} "
                          "(e.g. stages=[select])")
    spreads = c.get("spreads")
    if not isinstance(spreads, list) or not spreads or any(
            isinstance(x, bool) or not isinstance(x, (int, float)) or not x >= 0 for x in spreads):
        raise ConfigError(f"spreads={spreads!r} is invalid: expected a non-empty list of numbers ≥ 0 "
                          "(e.g. spreads=[1,0.75,0.5])")
    jobs = c.get("jobs")
    if jobs is not None:
        jobs = _whole(c, "jobs", 1)
    overrides = c.get("train_overrides")
    if not isinstance(overrides, list) or any(not isinstance(o, str) or "=" not in o for o in overrides):
        raise ConfigError(f"train_overrides={overrides!r} is invalid: expected a list of vip.train overrides "
                          "key=value (e.g. 'train_overrides=[\"model.budget.quick.max_epochs=2\"]')")
    return Settings(
        profile=c["profile"], stages=tuple(stages), physics_name=str(c["physics"].get("name")),
        physics=physics_params(c["physics"]), n_trials=_whole(c, "n_trials", 1),
        confirm_trials=_whole(c, "confirm_trials", 1), confirm_top=_whole(c, "confirm_top", 1),
        spreads=tuple(float(x) for x in spreads),
        duration_s=_number(c, "duration_s", "seconds > 0", lambda v: v > 0),
        seed=_whole(c, "seed", 0), population_seed=_whole(c, "population_seed", 0),
        people_per_group=_whole(c, "people_per_group", 1), vip_candidates=_whole(c, "vip_candidates", 1),
        vip_lr=_number(c, "vip_lr", "a learning rate > 0", lambda v: v > 0),
        tolerance=_number(c, "tolerance", "a relative difference > 0 (0.35: ±35 %)", lambda v: v > 0),
        jobs=jobs or os.cpu_count() or 1, force=_flag(c, "force"), report=Path(str(c["report"])), tracking=c["tracking"],
        inference=inference_settings(c.get("inference")),
        train_sections={k: c[k] for k in TRAIN_SECTIONS}, train_overrides=tuple(overrides))


@dataclass
class Selection:
    """The select stage's outcome (or the previous run's, read back for the summary)."""

    table: pd.DataFrame
    choice: dict[str, Choice]
    time_fly_s: float


@dataclass
class References:
    """The synthetic people each twin is measured against, flown on the selection's trials."""

    short: dict[str, pd.Series]      # MARS group → mean solo features on `n_trials` trials
    confirm: dict[str, pd.Series]    # MARS group → the same on `confirm_trials` trials
    ids: dict[str, str]              # MARS group → who they are ("17 MARS people")
    people: dict[tuple[str, str], tuple[pd.DataFrame, str]]  # (source, group) → per-person metrics, ids


def fly_mars_people(s: Settings, flights: SoloFlights, confirm_flights: SoloFlights) -> References:
    mars = {g: synthetic_people("mars", g, s.population_seed) for g in GROUPS}
    refs = References({}, {}, {}, {})
    short = flights.people([mars[g][0] for g in GROUPS])
    long = confirm_flights.people([mars[g][0] for g in GROUPS])
    for g, s_flight, per_person in zip(GROUPS, short, long):
        ids = mars[g][1]
        refs.short[g] = s_flight.mean()
        refs.confirm[g] = per_person.mean()
        refs.ids[g] = f"{len(ids)} MARS people"
        refs.people[("mars", g)] = (per_person, ", ".join(ids))
    return refs


def _uri(name: str, version) -> str:
    return f"models:/{name}/{version}"


def select_stage(s: Settings, flights: SoloFlights, confirm_flights: SoloFlights, refs: References):
    """→ (Selection, {group: its MARS twin}, {group: the networks a VIP twin may continue from})."""
    t0 = time.perf_counter()
    versions = zoo_versions("mars")
    if not versions:
        raise NoZooModel(f"no MARS zoo model is registered in {mlflow.get_registry_uri()}; "
                         f"train them with: {ZOO_COMMAND}")
    solo = flights.twins([(registry.load_torch(_uri(mv.name, mv.version)), mv.name, 1.0) for _, mv in versions])
    rows = []
    for (p, mv), feats in zip(versions, solo):
        rows.append(zoo_row(p, mv, feats))
        print(f"[vip] solo {mv.name} v{mv.version}: crashes {feats['crashes']:.0f}, "
              f"mean|θ| {feats['mean_abs_theta_deg']:.1f}°, RMS ω {feats['rms_omega_deg_s']:.0f}°/s")
    time_fly_s = time.perf_counter() - t0
    table, choice = select(pd.DataFrame(rows), refs.short, s.tolerance)

    def fly_candidates(pairs):
        uris = [_uri(r["name"], r["version"]) for r, _ in pairs]
        modules = {u: registry.load_torch(u) for u in dict.fromkeys(uris)}  # each network loaded once
        return confirm_flights.twins([(modules[u], r["name"], sp) for u, (r, sp) in zip(uris, pairs)])

    confirm(table, choice, refs.confirm, fly_candidates, s.confirm_top, s.spreads, s.tolerance)
    chosen, sources = {}, {}
    for g in GROUPS:
        r = table.loc[choice[g].index]
        mv = registry.resolve(_uri(r["name"], r["version"]))
        point_role(Model.twin(g, "mars"), f"{g}_mars", mv, choice[g].spread)
        chosen[g] = ZooNetwork.of(f"{r['name']}/{r['version']}")
        sources[g] = [ZooNetwork.of(f"{table.loc[i, 'name']}/{table.loc[i, 'version']}")
                      for i in vip_twin_sources(choice[g])]
        print(f"[vip] {g}_mars → {r['label']} ({r['name']} v{r['version']})")
    s.report.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(s.report.with_name("pilot_features.csv"), index=False)
    return Selection(table, choice, time_fly_s), chosen, sources


def registered_mars_twins() -> dict[str, ZooNetwork]:
    """The MARS twins an earlier selection registered (their cards' networks)."""
    return {g: ZooNetwork.of(twin_card(Model.twin_uri(g, "mars")).network) for g in GROUPS}


def _train_args(s: Settings) -> list[str]:
    return [f"profile={s.profile}", *s.train_overrides]


def vip_twin_chain(s: Settings, g: str, candidates: list[ZooNetwork]) -> tuple[Trained, list[Trained], pd.DataFrame, str]:
    """One group's VIP twin, in whichever process runs it: the group's VIP people flown, then its
    MARS candidates warm-started in turn until one is within the tolerance (vip.twins.fit.pick_vip_twin),
    each trained and flown at every spread. → (the best, every try, the people's per-person
    features, who they are). Registers the trained networks; the role is pointed by the caller."""
    flights = SoloFlights(s.physics, s.confirm_trials, s.duration_s, s.seed, 1, s.inference)
    people, ids = synthetic_people("vip", g, s.population_seed, s.people_per_group)
    per_person = flights.people([people])[0]
    ref = per_person.mean()

    def fit_and_fly(src: ZooNetwork) -> Trained:
        out = train(model_overrides(src, "vip", SUBSET_OF_GROUP[g])
                    + vip_twin_overrides(src, s.people_per_group, s.vip_lr)
                    + [f"seed={s.seed}", *_train_args(s)], s.train_sections)
        module = registry.load_torch(_uri(out.registered_name, out.version))
        sp, _, by_spread = best_spread(lambda xs: flights.twins([(module, f"{g}_vip", x) for x in xs]), ref, s.spreads)
        out.spread, out.continued_from = sp, src.network
        out.spread_flights = {x: {**f, "error": fidelity_error(f, ref)} for x, f in by_spread.items()}
        out.error = out.spread_flights[sp]["error"]
        return out

    best, tried = pick_vip_twin(candidates, fit_and_fly, s.vip_candidates, s.tolerance)
    return best, tried, per_person, ", ".join(ids)


def point_vip_twin(g: str, best: Trained, tried: list[Trained]) -> dict[str, Trained]:
    """Say what a group's VIP twin chain tried, point the role at its best; → the summary's rows."""
    for out in tried:
        print(f"[vip] {g}_vip from {out.continued_from}: {out.registered_name} v{out.version}, spread {out.spread:g} ("
              + ", ".join(f"{x:g}: {100 * f['error']:.0f} %" for x, f in out.spread_flights.items()) + ")")
    mv = registry.resolve(_uri(best.registered_name, best.version))
    point_role(Model.twin(g, "vip"), f"{g}_vip", mv, best.spread)
    print(f"[vip] {g}_vip → {mv.name} v{mv.version} (from {best.continued_from}), spread {best.spread:g}")
    return {f"{g}_vip" if out is best else f"{g}_vip try {k} (not chosen)": out for k, out in enumerate(tried, 1)}


def assistant_stage(s: Settings, good: ZooNetwork) -> Trained:
    """The Good architecture retrained on MARS Good data with seed + 1: the assistant of that
    architecture then loads a network distinct from the pilot (alias good_mars stays put)."""
    out = train(model_overrides(good, "mars", "good") + [f"seed={s.seed + 1}", *_train_args(s)], s.train_sections)
    mark_assistant_instance(out)
    return out


def _training_task(fn, s: Settings, *args):
    """`fn(s, *args)` in whichever process runs it: a worker first points MLflow at the store and
    takes one torch thread, as the selection's own process did."""
    tracking.prepare_store(s.tracking)
    one_torch_thread()
    return fn(s, *args)


def trainings(s: Settings, chosen: dict[str, ZooNetwork], sources: dict[str, list[ZooNetwork]],
              refs: References) -> dict[str, Trained]:
    """The twins and assistant stages (as `s.stages` says), their trainings run side by side.

    Why side by side: each of the four (a VIP twin per group, the assistant instance) trains on
    one thread, and none reads another's result, so `s.jobs` processes run them at once (the
    assistant first: it is the longest that never retries). Each is seeded on its own and trains
    and flies on one thread, so the models and figures are the same with one process or several;
    the roles are pointed here afterwards, in group order."""
    tasks = []
    if "assistant" in s.stages:
        tasks.append(("assistant", assistant_stage, (s, chosen["good"])))
    if "twins" in s.stages:
        tasks += [(g, vip_twin_chain, (s, g, sources.get(g) or [chosen[g]])) for g in GROUPS]
    n = min(s.jobs, len(tasks))
    if n <= 1:
        done = [fn(*args) for _, fn, args in tasks]
    else:
        from joblib import Parallel, delayed  # lazy, as in vip.solo_flights

        done = Parallel(n_jobs=n, backend="loky")(delayed(_training_task)(fn, *args) for _, fn, args in tasks)
    results = dict(zip([name for name, _, _ in tasks], done))
    trained = {}
    for g in GROUPS:
        if g in results:
            best, tried, per_person, ids = results[g]
            refs.people[("vip", g)] = (per_person, ids)  # the fidelity stage reuses this flight
            trained.update(point_vip_twin(g, best, tried))
    if "assistant" in results:
        trained["good assistant instance"] = results["assistant"]
    return trained


def fidelity_stage(s: Settings, confirm_flights: SoloFlights, refs: References) -> dict[str, TwinFidelity]:
    """Every registered twin, flown at its card's spread, beside its group's people."""
    twins = {}
    for src in ("mars", "vip"):
        for g in GROUPS:
            uri = Model.twin_uri(g, src)
            try:
                mv = registry.resolve(uri)
            except registry.ModelNotRegistered:
                continue
            twins[(src, g)] = (uri, card_of_version(mv, uri))
    solo = confirm_flights.twins([(registry.load_torch(uri), f"{g}_{src}", card.spread)
                                  for (src, g), (uri, card) in twins.items()])
    vip_people = {g: synthetic_people("vip", g, s.population_seed, s.people_per_group)
                  for src, g in twins if src == "vip" and ("vip", g) not in refs.people}
    refs.people.update({("vip", g): (per_person, ", ".join(vip_people[g][1])) for g, per_person in
                        zip(vip_people, confirm_flights.people([p for p, _ in vip_people.values()]))})
    out = {}
    for ((src, g), (_, card)), feats in zip(twins.items(), solo):
        twin, (per_person, ids) = f"{g}_{src}", refs.people[(src, g)]
        out[twin] = twin_fidelity(feats, per_person, s.tolerance, ids, card.network)
        print(f"[vip] fidelity {twin}: " + ", ".join(f"{k} {100 * out[twin].rel[k]:+.0f} %" for k in FIDELITY))
    return out


def previous_selection(report: Path) -> Selection | None:
    """The last select stage's table (pilot_features.csv beside the report), its exemplars read
    from the registered MARS twins; None if there is none."""
    prev = report.with_name("pilot_features.csv")
    if not prev.exists():
        return None
    table = pd.read_csv(prev)
    choice = {}
    for g in GROUPS:
        name = twin_card(Model.twin_uri(g, "mars")).network.rpartition("/")[0]
        choice[g] = Choice(index=int(table.index[table["name"] == name][0]), reference="synthetic people")
    return Selection(table, choice, math.nan)


def run(s: Settings) -> Summary | None:
    """Run the stages of `s`, write the summary and log it; returns it (None without a selection table)."""
    one_torch_thread()
    exp_id = tracking.prepare_store(s.tracking)
    key = resume.selection_key(s)
    done = None if s.force else resume.reusable_run(exp_id, key)
    if done is not None:
        resume.restore_reports(done, s.report)
        print(f"[vip] pilot selection: already FINISHED with these settings, zoo versions and data as run "
              f"{done.info.run_id}, every twin alias where it left it; skipped (force=true flies again). "
              f"Report: {s.report}")
        return None
    flights = SoloFlights(s.physics, s.n_trials, s.duration_s, s.seed, s.jobs, s.inference)
    confirm_flights = SoloFlights(s.physics, s.confirm_trials, s.duration_s, s.seed, s.jobs, s.inference)
    refs = fly_mars_people(s, flights, confirm_flights)
    selection, sources = None, {}
    if "select" in s.stages:
        selection, chosen, sources = select_stage(s, flights, confirm_flights, refs)
    else:
        chosen = registered_mars_twins()
    trained = trainings(s, chosen, sources, refs)
    fidelity = fidelity_stage(s, confirm_flights, refs) if "fidelity" in s.stages else {}
    if selection is None:
        selection = previous_selection(s.report)
    if selection is None:
        return None
    summary = Summary(physics=s.physics_name, n_trials=s.n_trials, duration_s=s.duration_s, seed=s.seed,
                      confirm_trials=s.confirm_trials, tolerance=s.tolerance, table=selection.table,
                      choice=selection.choice, time_fly_s=selection.time_fly_s, references=refs.short,
                      ref_ids=refs.ids, trained=trained, fidelity=fidelity)
    write_report(s.report, summary)
    with mlflow.start_run(experiment_id=exp_id, run_name="select_pilots",
                          tags={Tag.KIND: resume.KIND, Tag.GIT_COMMIT: tracking.git_commit(), Tag.RESUME_KEY: key,
                                **resume.roles_now()}):
        mlflow.log_params({"physics": s.physics_name, "n_trials": s.n_trials, "duration_s": s.duration_s,
                           "seed": s.seed, "profile": s.profile, "stages": ",".join(s.stages)})
        mlflow.log_artifact(str(s.report))
        if s.report.with_name("pilot_features.csv").exists():
            mlflow.log_artifact(str(s.report.with_name("pilot_features.csv")))
    print(f"[vip] report: {s.report}")
    return summary
