"""The CI gate: pass when the upper confidence bound of the lock-in probability of a finished
run is below the threshold, at the truth model's fidelity when the campaign ran one (else the
screen's). Exit 0 pass, 1 fail; every unusable input is a SpecError (exit 2), a run whose files
are not those its manifest records among them (tolerance.campaign.integrity)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tolerance.campaign import integrity, store
from tolerance.campaign.designs import figure, get_design
from tolerance.campaign.monte_carlo import NAME as MONTE_CARLO
from tolerance.specs.loading import SpecError

FIDELITIES = ("truth", "screen")


@dataclass(frozen=True)
class Verdict:
    """The gate's answer. `model` is the model whose probability was gated (`fidelity` truth or
    screen); `runs` its runs (truth runs, or every vehicle at screen fidelity) of which
    `n_lockin` locked in, over `vehicles` screened by `screen`."""

    passed: bool
    campaign: str
    fidelity: str
    model: str
    screen: str
    method: str
    vehicles: int
    runs: int
    n_lockin: int
    p_lockin: float
    ci_low: float
    ci_high: float
    threshold: float
    confidence: float
    effective_sample_size: float
    warnings: tuple[str, ...]
    detail: str = ""  # appended to a FAIL line: decided, undecided, or the runs it would take
    basis: str = field(default="", repr=False)  # the design's wording of what P rests on (ProbabilityResult.basis)

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "FAIL"

    @property
    def line(self) -> str:
        if self.basis:
            basis = self.basis
        elif self.fidelity == "truth":
            basis = (f"{self.runs:,} {self.model} runs over {self.vehicles:,} {self.screen}-screened vehicles, "
                     f"method {self.method}")  # fmt: skip
        else:
            basis = f"{self.n_lockin:,} of {self.vehicles:,} {self.model} vehicles, method {self.method}"
        return (
            f"{self.verdict} {self.campaign}: P(persistent lock-in) = {figure(self.p_lockin, self.threshold)} at {self.model} fidelity "
            f"({basis}); upper {100 * self.confidence:g}% bound {figure(self.ci_high, self.threshold)} "
            f"{'<' if self.passed else '>='} {self.threshold:g}" + ("" if self.passed else self.detail)
        )

    def payload(self) -> dict:
        """For `gate --json`: every field (ints as ints), the verdict word and line."""
        fields = {k: v for k, v in asdict(self).items() if k != "basis"}  # in the line
        return {"verdict": self.verdict, "line": self.line, **fields, "warnings": list(self.warnings)}


def evaluate(
    run_dir: Path,
    max_probability: float | None = None,
    confidence: float | None = None,
    max_disagreement: float = 0.1,
    fidelity: str | None = None,
    checked: integrity.CheckedRun | None = None,
) -> Verdict:
    """Verdict on a finished run; threshold and confidence default to the campaign's gate,
    fidelity to truth when the campaign ran a truth model (else screen). The run's files are
    verified against its manifest first (integrity.checked_run; `checked` when the caller did)."""
    checked = checked or integrity.checked_run(Path(run_dir))  # every file as the run wrote it, its figures consistent
    manifest = checked.manifest
    gate = manifest["gate"]
    threshold = gate.get("max_lockin_probability") if max_probability is None else max_probability
    confidence = gate.get("confidence") if confidence is None else confidence
    for name, value in (("--max-probability", threshold), ("--confidence", confidence)):
        if not isinstance(value, (int, float)) or not 0 < value < 1:
            raise SpecError(f"{name} (or the manifest's gate) must be a number in (0, 1), got {value!r}")
    if not isinstance(max_disagreement, (int, float)) or not 0 <= max_disagreement <= 1:  # NaN too
        raise SpecError(f"--max-disagreement must be a share of the classes in [0, 1], got {max_disagreement!r}")
    if fidelity not in (None, *FIDELITIES):
        raise SpecError(f"--fidelity must be one of {', '.join(FIDELITIES)}, got {fidelity!r}")
    models = (manifest.get("campaign_spec") or {}).get("models") or {}
    screen, truth = models.get("screen"), (manifest.get("truth_lockin") or {}).get("model")
    if not isinstance(screen, str):
        raise SpecError(f"{run_dir}/{store.MANIFEST} names no screen model (campaign_spec.models.screen): run the campaign again")
    if fidelity == "truth" and truth is None:
        raise SpecError(f"{run_dir}: the campaign ran no truth model (models.truth is null or truth_samples 0); use --fidelity screen")
    lock = manifest.get("lockin") or {}
    design = get_design(lock.get("method") or MONTE_CARLO)
    result = design.read(checked, Path(run_dir), screen, fidelity, confidence, threshold, max_disagreement)
    low, high, ess = result.bound(confidence)
    gated = {"p_lockin": result.p_lockin, "ci_low": low, "ci_high": high}
    integrity.check_bounds(gated, Path(run_dir) / store.LOCKIN)
    return Verdict(high < threshold, manifest["campaign"], result.fidelity, result.model, screen, result.method, result.vehicles,
                   result.runs, result.n_lockin, float(result.p_lockin), float(low), float(high), float(threshold),
                   float(confidence), float(ess), result.warnings, result.detail, result.basis)  # fmt: skip


def check_junit(path: Path) -> Path:
    """`--junit` path if a file can be written there (checked before the gate reads anything)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise SpecError(f"--junit {path}: folder {path.parent} does not exist")
    if path.is_dir():
        raise SpecError(f"--junit {path} is a folder; give a file name, e.g. {path / 'gate.xml'}")
    return path


# What XML 1.0 cannot hold (control characters but tab and newline, surrogates, U+FFFE/U+FFFF).
_NOT_XML = re.compile("[\x00-\x08\x0b-\x1f\x7f\ud800-\udfff\ufffe\uffff]")


def xml_safe(text: str) -> str:
    """text with every character XML cannot hold written as a \\xNN escape."""
    return _NOT_XML.sub(lambda m: f"\\x{ord(m.group()):02x}", str(text))


def junit_xml(verdict: Verdict, path: Path) -> None:
    """A JUnit report for CI systems: one test case, the verdict; its text is the verdict line,
    the warnings beside it."""
    case = ET.Element("testcase", classname="tolerance.gate", name=f"lockin_probability_{verdict.fidelity}")
    if not verdict.passed:
        ET.SubElement(case, "failure", message=xml_safe(verdict.line), type="LockinProbability").text = xml_safe(verdict.line)
    ET.SubElement(case, "system-out").text = xml_safe(verdict.line)
    if verdict.warnings:
        ET.SubElement(case, "system-err").text = xml_safe("\n".join(verdict.warnings))
    _write_junit(case, verdict.campaign, failures=0 if verdict.passed else 1, errors=0, path=path)


def junit_error(run_dir: Path, message: str, path: Path) -> None:
    """The JUnit report of a gate that could give no verdict (exit 2): one test case in error,
    the message as its text."""
    case = ET.Element("testcase", classname="tolerance.gate", name="lockin_probability")
    ET.SubElement(case, "error", message=xml_safe(message), type="UnusableRun").text = xml_safe(message)
    _write_junit(case, str(run_dir), failures=0, errors=1, path=path)


def _write_junit(case: ET.Element, name: str, failures: int, errors: int, path: Path) -> None:
    path = check_junit(path)
    suite = ET.Element("testsuite", name=xml_safe(f"tolerance gate: {name}"), tests="1", failures=str(failures), errors=str(errors))
    suite.append(case)
    root = ET.Element("testsuites")
    root.append(suite)
    try:
        store.atomic_write(path, lambda tmp: ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True))
    except OSError as exc:
        raise SpecError(f"--junit {path}: cannot write it ({exc.strerror or exc})") from None
