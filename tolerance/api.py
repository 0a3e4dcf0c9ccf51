"""The Python interface: everything the `tolerance` commands do, as objects and functions that
return pandas tables, for a notebook or a script. The CLI (tolerance.cli) parses its arguments,
calls these and prints what they return.

    from tolerance import api

    campaign = api.Campaign.from_yaml("configs/baseline-tolerances.yaml", {"samples": 4096})
    run = campaign.run()                         # into a temporary directory; out=... to keep it
    run.samples, run.lockin, run.truth           # pandas DataFrames
    run.verdict(max_probability=1e-3).passed     # the gate, at the campaign's confidence

Overrides are what `--set` takes, by the same dotted paths: a mapping {path: value} or
'path=value' texts. Every bad input raises tolerance.specs.SpecError with the CLI's message.
Heavy modules (numba kernels, scipy, pandas, matplotlib) are imported only by the calls that
need them.
"""

from __future__ import annotations

import copy
import tempfile
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tolerance.answers import AllocationResult, SensitivityResult, allocate, json_ready, sensitivity
from tolerance.design import design_study as design
from tolerance.models.registry import DEFAULT_MODEL
from tolerance.specs.errors import SpecError

# pydantic writes JSON Schema draft 2020-12; saying so lets editors and validators read it.
JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

if TYPE_CHECKING:
    import pandas as pd

    from tolerance.critical import Critical
    from tolerance.gate import Verdict
    from tolerance.specs.campaign import CampaignSpec
    from tolerance.specs.loading import Overrides
    from tolerance.specs.vehicle import VehicleConfig

__all__ = ["Bench", "Campaign", "Run", "Simulation", "allocate", "bench", "critical", "design", "json_ready", "open_run", "report",
           "schema", "sensitivity", "simulate", "verdict", "vehicle"]

def vehicle(config: str | Path | VehicleConfig, overrides: Overrides | None = None) -> VehicleConfig:
    """A vehicle config from a YAML file (or a VehicleConfig), the overrides applied; a campaign
    file is refused in one line, naming its vehicle."""
    from tolerance.specs.loading import build, override_pairs, read_yaml, set_path
    from tolerance.specs.vehicle import VehicleConfig

    if isinstance(config, VehicleConfig):
        values = config.model_dump()
        for path_value in override_pairs(overrides):
            set_path(values, *path_value)
        return build(VehicleConfig, values, "vehicle config") if overrides else config
    from tolerance.specs.campaign_file import is_campaign

    data = read_yaml(config)
    if is_campaign(data):
        named = f" (its vehicle is {data['vehicle']!r}, relative to it)" if isinstance(data.get("vehicle"), str) else ""
        raise SpecError(f"{config} is a campaign file, not a vehicle config{named}: give a vehicle config here "
                        "(a campaign is run by `tolerance run`)")  # fmt: skip
    for path_value in override_pairs(overrides):
        set_path(data, *path_value)
    return build(VehicleConfig, data, f"config {config}")


@dataclass(frozen=True)
class Campaign:
    """A campaign and its resolved vehicle (the campaign's `set` applied), as `tolerance run`
    reads them. `data` is the campaign as written, `path` the file it is read as (its
    `vehicle` is relative to that file's folder), `overrides` those applied to it."""

    spec: CampaignSpec
    vehicle: VehicleConfig
    data: dict = field(repr=False)
    path: Path
    overrides: tuple = ()

    @classmethod
    def from_yaml(cls, path: str | Path, overrides: Overrides | None = None) -> Campaign:
        """The campaign file at `path`; a vehicle config is refused in one line."""
        from tolerance.specs.campaign_file import is_campaign
        from tolerance.specs.loading import read_yaml

        data = read_yaml(path)
        if not is_campaign(data):
            raise SpecError(f"{path} is a vehicle config, not a campaign (a campaign names its `vehicle` and has "
                            "`tolerances`): give a campaign file such as configs/baseline-tolerances.yaml (one vehicle "
                            "is flown by `tolerance simulate` and `critical`)")  # fmt: skip
        return cls.from_dict(data, Path(path), overrides)

    @classmethod
    def from_dict(cls, data: dict, path: str | Path = "campaign.yaml", overrides: Overrides | None = None) -> Campaign:
        """A campaign built in Python: `data` holds what a campaign file would (a vehicle file
        by `vehicle`, relative to the folder of `path`, default the working directory)."""
        from tolerance.specs.loading import override_pairs

        return cls._resolved(data, Path(path), tuple(override_pairs(overrides)))

    @classmethod
    def _resolved(cls, data: dict, path: Path, pairs: tuple) -> Campaign:
        from tolerance.models.campaigns import resolve_campaign

        spec, resolved = resolve_campaign(data, path, pairs)
        return cls(spec, resolved, copy.deepcopy(data), path, pairs)  # the caller's dict may change later

    def with_overrides(self, overrides: Overrides) -> Campaign:
        """This campaign with more overrides (later ones win), as `--set` gives them."""
        from tolerance.specs.loading import override_pairs

        return Campaign._resolved(self.data, self.path, self.overrides + tuple(override_pairs(overrides)))

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def vehicle_path(self) -> Path:
        from tolerance.specs.campaign_file import vehicle_file

        return vehicle_file(self.path, self.spec)

    def describe(self) -> dict:
        """What `tolerance validate` says of a valid campaign: `screen_blind_to` the fields its
        screen leaves out, the truth giving the answer (tolerance.models.represented);
        `cannot_pass` why its fixed truth budget cannot pass the gate, else None
        (tolerance.specs.budget.budget_note). SpecError when the run would need more memory
        than the machine has (a run checks it again with its --jobs)."""
        from tolerance.models.represented import blind_screen
        from tolerance.specs.budget import budget_note
        from tolerance.specs.limits import check_memory

        check_memory(self.spec, self.vehicle)
        gate = self.spec.gate
        need, cannot = budget_note(self.spec)
        return {
            "valid": True, "kind": "campaign", "config": str(self.path), "name": self.name, "samples": self.spec.samples,
            "seed": self.spec.seed, "design": self.spec.design, "models": self.spec.models.model_dump(),
            "tolerances": {key: dist.model_dump() for key, dist in self.spec.tolerances.items()},
            "vehicle": {"config": str(self.vehicle_path), "name": self.vehicle.name, "set": self.spec.set},
            "gate": gate.model_dump(), "screen_blind_to": list(blind_screen(self.spec, self.vehicle)),
            "truth_runs_to_pass": need, "can_pass": cannot is None, "cannot_pass": cannot,
        }  # fmt: skip

    def default_out(self, suffix: str = "") -> Path:
        """runs/<name><suffix>, under runs/ whatever the name holds (store.default_out)."""
        from tolerance.campaign.store import default_out

        return default_out(self.name, suffix)

    def plan(self, out: str | Path | None = None, jobs: int = 1, resume: bool = False, backend: str = "loky",
             scheduler: str | None = None) -> dict:  # fmt: skip
        """`tolerance run --dry-run`: the plan and its estimated time and memory; writes nothing."""
        from tolerance.campaign.plan import run_plan

        return run_plan(self.spec, self.vehicle, Path(out) if out else self.default_out(), jobs=jobs, resume=resume,
                        backend=backend, scheduler=scheduler)  # fmt: skip

    def run(self, out: str | Path | None = None, jobs: int = 1, resume: bool = False, backend: str = "loky",
            scheduler: str | None = None, keep_chunks: bool = False, progress: bool = False) -> Run:  # fmt: skip
        """`tolerance run`: the campaign into `out` (a temporary directory, removed with the
        returned Run, when None). A complete run of the same config in `out` is returned as it
        is (Run.nothing_to_do)."""
        from tolerance.campaign.runner import run_campaign

        keep = None if out is not None else tempfile.TemporaryDirectory(prefix=f"tolerance-{self.name}-")
        run_dir = Path(out) if out is not None else Path(keep.name) / "run"
        manifest = run_campaign(self.spec, self.vehicle, run_dir, jobs=jobs, resume=resume, backend=backend,
                                scheduler=scheduler, progress=progress, keep_chunks=keep_chunks)  # fmt: skip
        return Run(run_dir, manifest, keep)

    def allocate(self, target: float, confidence: float = 0.95, scale: list[str] | None = None, model: str | None = None,
                 out: str | Path | None = None, jobs: int = 1) -> AllocationResult:  # fmt: skip
        """`tolerance allocate`: the largest common scale s* on the widths at `scale` (default
        every tolerance) at which the upper bound on P(lock-in) meets `target`, at the truth's
        fidelity when the campaign has a truth model and `model` is None (confirmed by
        multi-fidelity runs with `jobs` workers); with `out`, its figure, P(s) table and
        report.json written there."""
        return allocate(self, target, confidence, scale, model, out, jobs)

    def sensitivity(self, base_samples: int = 32768, model: str | None = None, out: str | Path | None = None,
                    jobs: int = 1) -> SensitivityResult:  # fmt: skip
        """`tolerance sensitivity`: Sobol indices and P(lock-in) with each width halved; the
        recommended halving confirmed at the truth's fidelity when the campaign has a truth
        model and `model` is None."""
        return sensitivity(self, base_samples, model, out, jobs)


@dataclass
class Run:
    """A finished campaign run: its directory and manifest, its tables read when first asked for."""

    run_dir: Path
    manifest: dict
    _keep: Any = field(default=None, repr=False)  # the TemporaryDirectory of a run given no out

    @property
    def nothing_to_do(self) -> bool:
        """The run directory held this run complete already: nothing was computed."""
        return bool(self.manifest.get("nothing_to_do"))

    @cached_property
    def samples(self) -> pd.DataFrame:
        """samples.parquet: one row per vehicle, its sampled fields and the screen's outcome."""
        return self._read("samples.parquet")

    @cached_property
    def lockin(self) -> pd.DataFrame:
        """lockin.parquet: the probability tables (overall, per `tables` entry, limits, classes, strata)."""
        return self._read("lockin.parquet")

    @cached_property
    def truth(self) -> pd.DataFrame | None:
        """truth.parquet: the truth runs beside the screen's figures (None without a truth model)."""
        return self._read("truth.parquet") if "truth.parquet" in self.manifest.get("files", ()) else None

    @property
    def answer(self) -> dict:
        """The probability that is the answer: the truth's when the campaign ran one, else the screen's."""
        return self.manifest["truth_lockin"] or self.manifest["lockin"]

    def verdict(self, max_probability: float | None = None, confidence: float | None = None, fidelity: str | None = None,
                max_disagreement: float = 0.1) -> Verdict:  # fmt: skip
        """`tolerance gate`: PASS when the upper bound at `confidence` is below `max_probability`
        (both default to the campaign's gate), at the truth's fidelity when it ran one."""
        return verdict(self.run_dir, max_probability, confidence, fidelity, max_disagreement)

    def report(self, out: str | Path | None = None) -> dict:
        """`tolerance report`: index.html and its PNGs into `out` (default RUN_DIR/report)."""
        return report(self.run_dir, out)

    def _read(self, name: str) -> pd.DataFrame:
        import pandas as pd

        return pd.read_parquet(self.run_dir / name)


def open_run(run_dir: str | Path) -> Run:
    """A complete run directory written by `tolerance run` (or Campaign.run)."""
    from tolerance.campaign.store import complete_run

    return Run(Path(run_dir), complete_run(Path(run_dir)))


def verdict(run_dir: str | Path, max_probability: float | None = None, confidence: float | None = None,
            fidelity: str | None = None, max_disagreement: float = 0.1) -> Verdict:  # fmt: skip
    """Run.verdict of the run in `run_dir` (tolerance.gate.Verdict: passed, line, p_lockin, ci_high, ...)."""
    from tolerance.gate import evaluate

    return evaluate(Path(run_dir), max_probability, confidence, max_disagreement, fidelity)


def report(run_dir: str | Path, out: str | Path | None = None) -> dict:
    """Run.report of the run in `run_dir`: what was written (out, files, verdict, timings_s)."""
    from tolerance.report.build import build_report

    return build_report(Path(run_dir), Path(out) if out is not None else None)


@dataclass(frozen=True)
class Simulation:
    """One vehicle flown by one model: its history (t_s, h_ft, ..., p_rad_s, p_cr_rad_s, ...) and outcome."""

    vehicle: VehicleConfig
    model: str
    history: pd.DataFrame
    outcome: pd.Series

    @property
    def roll_class(self) -> str:
        return str(self.outcome["roll_class"])

    def write_history(self, path: str | Path) -> None:
        """The history into `path`, parquet or CSV by its suffix, atomically (a temporary file
        renamed into place); SpecError for another suffix or a folder that does not exist."""
        from tolerance.campaign.store import atomic_write

        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".parquet", ".csv"):
            raise SpecError(f"--out {path}: the file must end in .parquet or .csv")
        if not path.parent.exists():
            raise SpecError(f"--out {path}: folder {path.parent} does not exist")
        frame = self.history
        atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False) if suffix == ".parquet" else frame.to_csv(tmp, index=False))


def simulate(config: str | Path | VehicleConfig, model: str = DEFAULT_MODEL, overrides: Overrides | None = None) -> Simulation:
    """`tolerance simulate`: one vehicle's roll history and outcome; a vehicle whose outcome is
    not finite is refused."""
    from tolerance.models import get_model
    from tolerance.models.batch import make_batch
    from tolerance.models.outcome import nonfinite
    from tolerance.models.represented import check_vehicle
    from tolerance.specs.limits import check_vehicle_memory

    chosen = vehicle(config, overrides)
    check_vehicle_memory(chosen, 1)
    chosen_model = get_model(model)
    check_vehicle(chosen_model, chosen)  # no field the model would leave out
    history, outcome = chosen_model.simulate(make_batch(chosen))
    bad = nonfinite(outcome.to_frame().T).iloc[0]
    if bad:
        raise SpecError(
            f"{config}: this vehicle's outcome is not finite ({bad} = {outcome[bad]}): its inputs lie outside "
            f"what the {model} model can represent (e.g. a mass, inertia or C_m_alpha far from any vehicle's)"
        )
    return Simulation(chosen, model, history, outcome)


def critical(config: str | Path | VehicleConfig, plane: str, model: str = DEFAULT_MODEL,
             overrides: Overrides | None = None) -> Critical:  # fmt: skip
    """`tolerance critical`: the critical asymmetry in `plane` ('in' or 'out') by bisection on
    the roll class, with the closed-form criterion at max q (tolerance.critical.Critical)."""
    from tolerance.critical import GRID, critical_asymmetry
    from tolerance.models import evaluator, get_model
    from tolerance.models.represented import check_vehicle
    from tolerance.specs.limits import check_vehicle_memory

    chosen = vehicle(config, overrides)
    check_vehicle_memory(chosen, GRID)
    check_vehicle(get_model(model), chosen)  # no field the model would leave out
    return critical_asymmetry(chosen, plane, evaluator(model, chosen))


@dataclass(frozen=True)
class Bench:
    """`tolerance bench`: `figures` (the target CPU, the --sizes table of one model and every
    model's figures, what --json prints) and `sections`, every model's figures by title."""

    figures: dict
    sections: list[tuple[str, dict]]


def bench(config: str | Path | VehicleConfig, model: str, sizes: list[int], every_model: bool = True,
          overrides: Overrides | None = None) -> Bench:  # fmt: skip
    """`tolerance bench`: `model` on batches of `sizes` vehicles sharing one trajectory, then
    (every_model) every model on one shared trajectory and on vehicles each with its own."""
    from tolerance.bench import bench_full_tolerances, bench_models, bench_sizes, bench_trajectories
    from tolerance.simd import target
    from tolerance.specs.limits import check_vehicle_memory

    chosen = vehicle(config, overrides)
    check_vehicle_memory(chosen, max(sizes))
    figures, sections = {**target(), **bench_sizes(chosen, model, sizes)}, []
    if every_model:
        sections = [("every model on one shared trajectory, all cores:", bench_models(chosen)),
                    ("every vehicle its own mass, inertias, aerodynamic scales and entry (trajectories included), all cores:",
                     {**bench_trajectories(chosen), **bench_full_tolerances(chosen)})]  # fmt: skip
        for _, found in sections:
            figures.update(found)
    return Bench(figures, sections)


def schema(which: str) -> dict:
    """`tolerance schema`: the JSON Schema (draft 2020-12) of a campaign or a vehicle config."""
    from tolerance.specs.campaign import CampaignSpec
    from tolerance.specs.vehicle import VehicleConfig

    model = {"campaign": CampaignSpec, "vehicle": VehicleConfig}[which]
    return {"$schema": JSON_SCHEMA_DIALECT, **model.model_json_schema()}
