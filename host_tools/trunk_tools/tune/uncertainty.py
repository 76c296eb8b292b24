"""What the tuner knows about the robot: the nominal robot (the model's preset, or a robot file) and the
distribution of the robots it may be, from which the Monte Carlo draws.

Two sources:
- `--spread NAME=P%,NAME=LO:HI,...` over robot-file keys (`trunk-sim parameters --json`): `P%` is uniform
  within ±P % of the nominal value (for `masses`, each link's mass drawn independently), `LO:HI` uniform
  between the two values. A spread that leaves the parameter's physical range is refused, never clamped.
- a fit document (`--uncertainty FILE`, what `./trunk identify` writes as `identified.fit.json`): the fitted
  parameters' estimates and covariance; robots are drawn from the multivariate normal (estimate, covariance),
  a draw outside a physical range rejected and drawn again (the count is reported). A list element is named
  `masses[0]`, `masses[1]`, ...

A drawn robot is a dict of robot-file keys (the nominal robot's keys with the drawn ones replaced); `points`
turns it into the binding's point fields (kd and tension-tau are a point's own fields) and robot text.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..robot_file import RobotFileError, parameters as robot_parameters, split_for_sweep

# model.md's link masses of the presets (40 kg/m), from the hip; a user trunk (`links`) the same density.
PRESET_MASSES = {"A": [10.0] * 4, "B": [16.0, 12.0, 8.0, 4.0], "C": [4.0, 8.0, 12.0, 16.0], "rigid": [40.0]}
TRUNK_DENSITY_KG_M = 40.0
LINK_MASS_RANGE = (0.1, 1000.0)  # sim/robot_parameters.hpp kLinkMassMin_kg, kLinkMassMax_kg
# Robot-file keys that are a sweep point's own fields (sim/batch/sweep_point.hpp), with the field's name.
POINT_FIELDS = {"kd": "kd", "tension-tau": "tension_tau"}
# A draw outside the physical ranges is drawn again: at most this many attempts per robot on average.
MAX_REJECTION_FACTOR = 100


class UncertaintyError(ValueError):
    """Uncertainty that cannot be used as given: one line for the user."""


@dataclass(frozen=True)
class Range:
    min: float
    max: float
    unit: str


def ranges(build: Path | str | None = None) -> dict[str, Range]:
    """The physical range of every key a spread or a fit may name (masses: each link's)."""
    try:
        table = robot_parameters(build)
    except RobotFileError as e:
        raise UncertaintyError(str(e)) from None
    out = {n: Range(p.min, p.max, p.unit) for n, p in table.items()}
    out.setdefault("masses", Range(*LINK_MASS_RANGE, "kg"))
    return out


def nominal_robot(model: str, base: dict, build: Path | str | None = None) -> dict[str, Any]:
    """Every uncertain-able key's nominal value: the robot file's where it sets it, else model.md's."""
    table = robot_parameters(build)
    nominal: dict[str, Any] = {n: float(p.default) for n, p in table.items()}
    if "links" in base and "masses" not in base:
        nominal["masses"] = [TRUNK_DENSITY_KG_M * float(x) for x in base["links"]]
    else:
        nominal["masses"] = list(PRESET_MASSES.get(model, PRESET_MASSES["A"]))
    for k, v in base.items():
        if k in nominal:
            nominal[k] = [float(x) for x in v] if isinstance(v, list) else v
    return nominal


@dataclass(frozen=True)
class Spread:
    name: str      # robot-file key
    kind: str      # "percent" or "interval"
    lo: float      # percent: -P/100 ; interval: LO
    hi: float      # percent: +P/100 ; interval: HI
    text: str      # as given

    def bounds(self, nominal: float) -> tuple[float, float]:
        if self.kind == "percent":
            return nominal * (1.0 + self.lo), nominal * (1.0 + self.hi)
        return self.lo, self.hi


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_spread(text: str, rng_table: dict[str, Range], nominal: dict[str, Any]) -> list[Spread]:
    """`kd=20%,tension-tau=0.01:0.05,masses=15%`; UncertaintyError (one line) for a bad item, an unknown key,
    a key given twice or a spread that leaves the physical range."""
    out: list[Spread] = []
    seen: set[str] = set()
    if not text.strip():
        raise UncertaintyError("--spread: empty (expected NAME=P% or NAME=LO:HI, comma separated)")
    for item in text.split(","):
        item = item.strip()
        m = re.fullmatch(rf"([a-z][a-z-]*)=(?:({_NUMBER})%|({_NUMBER}):({_NUMBER}))", item)
        if not m:
            raise UncertaintyError(f"--spread: '{item}' is not NAME=P% or NAME=LO:HI (e.g. kd=20%, tension-tau=0:0.04)")
        name = m.group(1)
        if name not in rng_table:
            raise UncertaintyError(f"--spread: unknown parameter '{name}' (robot-file keys: {', '.join(sorted(rng_table))})")
        if name in seen:
            raise UncertaintyError(f"--spread: '{name}' given twice")
        seen.add(name)
        r = rng_table[name]
        if m.group(2) is not None:
            p = float(m.group(2))
            if not (0.0 <= p < 100.0 and math.isfinite(p)):
                raise UncertaintyError(f"--spread: {item}: the percentage must be in [0, 100)")
            s = Spread(name, "percent", -p / 100.0, p / 100.0, item)
            noms = nominal[name] if isinstance(nominal[name], list) else [nominal[name]]
            if p > 0 and all(n == 0 for n in noms):
                raise UncertaintyError(f"--spread: {item}: the nominal {name} is 0, so ±{p:g} % spreads nothing; "
                                       f"give it as {name}=LO:HI")
        else:
            lo, hi = float(m.group(3)), float(m.group(4))
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
                raise UncertaintyError(f"--spread: {item}: LO:HI needs finite LO <= HI")
            s = Spread(name, "interval", lo, hi, item)
            noms = nominal[name] if isinstance(nominal[name], list) else [nominal[name]]
        for i, n in enumerate(noms):
            a, b = s.bounds(float(n))
            if a < r.min or b > r.max:
                what = f"{name}[{i}]" if isinstance(nominal[name], list) else name
                raise UncertaintyError(f"--spread: {item}: {what} would range over [{a:g}, {b:g}] {r.unit}, outside "
                                       f"its physical range [{r.min:g}, {r.max:g}] {r.unit}")
        out.append(s)
    return out


_ELEMENT = re.compile(r"([a-z][a-z-]*)\[(\d+)\]")


def _split_name(name: str) -> tuple[str, int | None]:
    m = _ELEMENT.fullmatch(name)
    return (m.group(1), int(m.group(2))) if m else (name, None)


@dataclass
class FitUncertainty:
    names: list[str]           # covariance names: robot-file keys or masses[i]
    mean: np.ndarray
    cov: np.ndarray
    estimates: dict[str, float]  # every parameter's estimate, by name (masses[i] included)
    path: str


def read_fit(path: Path | str, rng_table: dict[str, Range], model: str) -> FitUncertainty:
    """Issue 22's fit document; UncertaintyError naming the file for anything it cannot use."""
    where = f"--uncertainty {path}"
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise UncertaintyError(f"{where}: cannot be read ({e.strerror})") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise UncertaintyError(f"{where}: not valid JSON ({e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("parameters"), dict):
        raise UncertaintyError(f"{where}: not a fit document (needs a \"parameters\" object)")
    if isinstance(doc.get("model"), str) and doc["model"] != model:
        raise UncertaintyError(f"{where}: a fit of model {doc['model']}'s robot, not of --model {model}")
    estimates: dict[str, float] = {}
    for name, p in doc["parameters"].items():
        key, idx = _split_name(name)
        if key not in rng_table:
            raise UncertaintyError(f"{where}: unknown parameter '{name}'")
        est = p.get("estimate") if isinstance(p, dict) else None
        if isinstance(est, bool) or not isinstance(est, (int, float)) or not math.isfinite(est):
            raise UncertaintyError(f"{where}: parameter '{name}' has no finite \"estimate\"")
        estimates[name] = float(est)
    cov_doc = doc.get("covariance")
    if not isinstance(cov_doc, dict) or not isinstance(cov_doc.get("names"), list) \
            or not isinstance(cov_doc.get("matrix"), list):
        raise UncertaintyError(f"{where}: needs \"covariance\": {{\"names\": [...], \"matrix\": [[...]]}}")
    names = cov_doc["names"]
    if not all(isinstance(n, str) for n in names) or len(set(names)) != len(names):
        raise UncertaintyError(f"{where}: covariance names must be distinct parameter names")
    for n in names:
        if n not in estimates:
            raise UncertaintyError(f"{where}: covariance names '{n}', which has no entry in \"parameters\"")
    try:
        cov = np.array(cov_doc["matrix"], dtype=float)
    except (TypeError, ValueError):
        raise UncertaintyError(f"{where}: the covariance matrix is not a matrix of numbers") from None
    if cov.shape != (len(names), len(names)) or not np.all(np.isfinite(cov)):
        raise UncertaintyError(f"{where}: the covariance matrix must be {len(names)}x{len(names)} finite numbers")
    if not np.allclose(cov, cov.T, rtol=1e-6, atol=1e-12):
        raise UncertaintyError(f"{where}: the covariance matrix is not symmetric")
    if len(names) and np.linalg.eigvalsh(cov).min() < -1e-9 * max(1.0, float(np.abs(cov).max())):
        raise UncertaintyError(f"{where}: the covariance matrix is not positive semi-definite")
    mean = np.array([estimates[n] for n in names], dtype=float)
    return FitUncertainty(list(names), mean, cov, estimates, str(path))


@dataclass
class Uncertainty:
    """The nominal robot and how the robots around it are drawn."""
    model: str
    base: dict                      # the robot file's object ({} for the model's robot)
    nominal: dict[str, Any]
    spreads: list[Spread] = field(default_factory=list)
    fit: FitUncertainty | None = None
    rng_table: dict[str, Range] = field(default_factory=dict)
    rejected: int = 0               # fit draws outside the physical ranges, drawn again

    @property
    def zero(self) -> bool:
        if self.fit is not None:
            return not np.any(self.cov_nonzero())
        return all(s.lo == s.hi == 0.0 or (s.kind == "interval" and s.lo == s.hi) for s in self.spreads)

    def cov_nonzero(self) -> np.ndarray:
        return np.abs(self.fit.cov) > 0 if self.fit is not None else np.zeros(0)

    def centre(self) -> dict[str, Any]:
        """The robot the uncertainty is centred on: the nominal, with a fit's estimates."""
        robot = {k: (list(v) if isinstance(v, list) else v) for k, v in self.nominal.items()}
        if self.fit is not None:
            for name, est in self.fit.estimates.items():
                key, idx = _split_name(name)
                if idx is None:
                    robot[key] = est
                else:
                    if idx >= len(robot[key]):
                        raise UncertaintyError(f"--uncertainty {self.fit.path}: '{name}' beyond the robot's "
                                               f"{len(robot[key])} links")
                    robot[key][idx] = est
        return robot

    def describe(self) -> dict:
        if self.fit is not None:
            return {"source": "fit", "file": self.fit.path, "parameters": self.fit.names,
                    "std": {n: float(math.sqrt(max(self.fit.cov[i, i], 0.0))) for i, n in enumerate(self.fit.names)}}
        return {"source": "spread", "spread": ",".join(s.text for s in self.spreads)}

    def key(self) -> str:
        """A short hash of everything that defines the distribution (the study's name holds it)."""
        doc = {"model": self.model, "base": self.base, "describe": self.describe()}
        if self.fit is not None:
            doc["mean"] = self.fit.mean.tolist()
            doc["cov"] = self.fit.cov.tolist()
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:12]

    def draw(self, n: int, rng: np.random.Generator) -> list[dict[str, Any]]:
        """n robots (robot-file keys -> values; only the keys that vary, on top of the base file)."""
        centre = self.centre()
        robots: list[dict[str, Any]] = []
        attempts = 0
        while len(robots) < n:
            robot: dict[str, Any] = {}
            if self.fit is not None and self.fit.names:
                attempts += 1
                if attempts > MAX_REJECTION_FACTOR * max(n, 10):
                    raise UncertaintyError(f"--uncertainty {self.fit.path}: fewer than 1 in {MAX_REJECTION_FACTOR} "
                                           "draws lies inside the physical ranges; the fit is not usable as it is")
                x = rng.multivariate_normal(self.fit.mean, self.fit.cov, method="eigh")
                inside = True
                for name, v in zip(self.fit.names, x):
                    key, idx = _split_name(name)
                    r = self.rng_table[key]
                    if not (r.min <= v <= r.max):
                        inside = False
                        break
                    if idx is None:
                        robot[key] = float(v)
                    else:
                        robot.setdefault(key, list(centre[key]))[idx] = float(v)
                if not inside:
                    self.rejected += 1
                    continue
            for s in self.spreads:
                nom = centre[s.name]
                if isinstance(nom, list):
                    robot[s.name] = [float(rng.uniform(*s.bounds(float(v)))) for v in nom]
                else:
                    robot[s.name] = float(rng.uniform(*s.bounds(float(nom))))
            robots.append(robot)
        return robots

    def point_fields(self, drawn: dict[str, Any] | None) -> tuple[dict[str, Any], str]:
        """(the point's own fields, the robot text) of a drawn robot (None: the uncertainty's centre)."""
        robot = dict(self.base)
        if drawn is None:
            if self.fit is not None:  # the fitted robot itself
                c = self.centre()
                for name in self.fit.estimates:
                    key, _ = _split_name(name)
                    robot[key] = c[key]
        else:
            robot.update(drawn)
        own, rest = split_for_sweep(robot)
        fields: dict[str, Any] = {}
        for k, v in robot.items():
            if k in POINT_FIELDS:
                fields[POINT_FIELDS[k]] = float(v)
        for dest, text in own.items():
            name = dest.replace("_", "-")
            if name in POINT_FIELDS:
                continue
            if dest in ("support", "friction", "model"):
                fields[dest] = text
            elif dest == "control_hz":
                fields["control_period_us"] = int(round(1e6 / float(text)))
            else:
                fields[dest] = float(text)
        return fields, rest


def make(model: str, base: dict, spread: str | None, fit_path: Path | None,
         build: Path | str | None = None) -> Uncertainty:
    table = ranges(build)
    nominal = nominal_robot(model, base, build)
    u = Uncertainty(model, base, nominal, rng_table=table)
    if fit_path is not None:
        u.fit = read_fit(fit_path, table, model)
        u.centre()  # checks masses[i] against the robot's links
    if spread is not None:
        u.spreads = parse_spread(spread, table, u.centre())
        if u.fit is not None:
            clash = {s.name for s in u.spreads} & {_split_name(n)[0] for n in u.fit.names}
            if clash:
                raise UncertaintyError(f"--spread {', '.join(sorted(clash))}: the fit gives its distribution already")
    return u


def fit_beside(robot_path: Path) -> Path:
    """identified.json -> identified.fit.json (where ./trunk identify writes the fit)."""
    name = robot_path.name
    stem = name[:-5] if name.endswith(".json") else name
    return robot_path.with_name(stem + ".fit.json")
