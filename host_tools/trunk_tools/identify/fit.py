"""The fit: the robot file's physical parameters that make the replayed runs match the recorded ones.

Bounded nonlinear least squares (scipy.optimize.least_squares, trust-region reflective) over the parameters in
scaled coordinates (log of value / nominal for a positive parameter, value / a typical size for one whose
nominal is 0), each bounded by its physical range (sim/robot_parameters.hpp) intersected with the user's.
Residuals: every recorded sensor signal cycle by cycle minus its replay, divided by its standard deviation
sigma = sqrt(q^2/12 + noise^2) (q the DBC's scale factor, the quantisation step; noise what the signal shows
while the robot is at rest before the Start). The Jacobian is a forward difference, all its replays in one
batch on the workers. Several starts: the nominal and seeded ones around it; the best cost wins.

At the optimum: covariance = s^2 (J^T J)^-1 with s^2 = max(1, chi^2 / (m - p)) (never tighter than the noise
model), 95 % intervals (log coordinates: a multiplicative interval), the correlation matrix, the singular
values. A parameter is identifiable when its interval is narrow (relative half-width <= IDENT_REL, or for a
parameter whose nominal is 0, <= its typical size) and it is not in a near-collinear pair (|rho| > IDENT_RHO
with a wider partner). The first fit takes every candidate; the unidentifiable ones are then fixed at their
nominal values and the rest fitted again, so the estimates and the covariance are those of the identifiable set.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .replay import Replayer, as_series, make_point
from .series import RecordedRun, Series, difference, sensor_keys, signal_defs

# Trunk presets' link masses (model.md: 40 kg/m), from the hip.
PRESET_MASSES = {"A": [10.0, 10.0, 10.0, 10.0], "B": [16.0, 12.0, 8.0, 4.0], "C": [4.0, 8.0, 12.0, 16.0],
                 "rigid": [40.0]}
# A parameter whose nominal is 0 is fitted linearly in units of this size (and judged against it).
TYPICAL = {"tension-tau": 0.01, "hip-drive-tau": 0.002, "hip-encoder-offset": 0.002}
# Discrete (whole control periods): not a least-squares parameter.
NOT_FITTED = {"hip-drive-delay": "discrete (whole control periods): profiled over 0..3 periods after the fit, "
                                  "not a least-squares parameter (no --bounds)"}
FD_STEP_LOG, FD_STEP_LINEAR = 0.01, 0.25  # the Jacobian's forward steps in the scaled coordinates
# Fitted first (the others at their nominal), then every candidate from there: a continuation that keeps the
# many-parameter fit out of the valleys a start far from the optimum leads it into (measured: fitting every
# candidate at once, or all but the ground's first, ended 10 to 50 times above the truth's cost).
PRIMARY = ("kd", "tension-tau", "disc-stiffness-scale", "hip-torque-scale", "hip-encoder-offset", "head-mass")
IDENT_REL = 0.10   # 95 % half-width relative to the estimate
IDENT_RHO = 0.995  # |correlation| beyond which a pair is not separately identifiable
# Reduced chi^2 beyond which the replays do not explain the runs: no interval from such a fit means anything,
# and no parameter is called identifiable. Measured (two to five runs, 0.5 mrad of encoder noise): fits that
# recovered the truth 9 (a hidden robot), 160 and 164 (the nominal robot, two runs and five full ones; the
# truth's own replays of that hidden robot's runs: 260, the noise drives the firmware's loop); fits that ended
# in false minima with narrow
# intervals excluding the truth 590 and 900; a stalled fit 1.1e4; a drive lagging 4 ms above 1e5. The margin
# between the good and the false is less than 2: a guard, not a proof (a good fit above it is called
# unidentifiable, the safe side).
CHI2_POOR = 300.0

# What would identify each parameter when the runs given cannot.
EXPERIMENTS = {
    "kd": "the trunk's free oscillation after a tap with the trunk upright (decay rate of the link pitches)",
    "tension-tau": "tension steps with the trunk supported (WINCH_CMD steps against WINCH_FB)",
    "head-mass": "static holds at several hip angles with the trunk stiff (hip torque against angle)",
    "disc-stiffness-scale": "a push on the upright stiff trunk, or transitions at several K_low (link pitch swings)",
    "contact-stiffness": "a foot force plate or the lower body's height (no signal on the bus shows the ground's "
                         "compression; a drop test onto the feet with an IMU on the leg)",
    "contact-damping": "a drop or tap test with a foot force plate or an IMU on the leg (bounce decay)",
    "friction-coefficient": "a pull or push test that makes the feet slide (the transitions keep them stuck)",
    "hip-drive-tau": "a small hip chirp or torque steps while the trunk is supported (HIP_CMD against HIP_FB torque)",
    "hip-torque-scale": "hip torque steps against a known load (HIP_CMD against HIP_FB torque)",
    "hip-encoder-offset": "a still pose at a known hip angle (POSTURE link 1 against HIP_FB angle, feet flat)",
    "hip-drive-delay": "hip torque steps while the trunk is supported (the cycles between HIP_CMD and HIP_FB)",
}


def _experiment(name: str) -> str:
    base = name.split("[")[0]
    if base == "masses":
        return ("static holds at several hip angles with the trunk stiff, and swings at several speeds (hip torque "
                "against angle and acceleration separates the links' masses)")
    return EXPERIMENTS.get(base, "a run that moves it")


class FitError(ValueError):
    """Bad --fit or --bounds: one line."""


@dataclass(frozen=True)
class FitParam:
    name: str        # robot-file key; a link mass is masses[i]
    nominal: float
    lo: float        # physical range ∩ user bounds
    hi: float
    unit: str
    log: bool        # fitted as log(value / nominal)
    scale: float     # linear: value / scale

    def to_x(self, v: float) -> float:
        return math.log(v / self.nominal) if self.log else v / self.scale

    def from_x(self, x: float) -> float:
        v = self.nominal * math.exp(x) if self.log else x * self.scale
        return min(max(v, self.lo), self.hi)

    def x_bounds(self) -> tuple[float, float]:
        if self.log:
            return math.log(max(self.lo, self.nominal * 1e-3) / self.nominal), math.log(self.hi / self.nominal)
        return self.lo / self.scale, self.hi / self.scale


def candidate_names(model: str, table: dict) -> list[str]:
    """Every parameter least squares can fit, in the table's order, link masses last."""
    names = [n for n in table if n not in NOT_FITTED]
    return names + [f"masses[{i}]" for i in range(len(PRESET_MASSES.get(model, [])))]


def parse_bounds(text: str | None) -> dict[str, tuple[float, float]]:
    """NAME=LO:HI,NAME=LO:HI -> {name: (lo, hi)}; FitError on a malformed entry."""
    out: dict[str, tuple[float, float]] = {}
    if not text:
        return out
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        name, eq, rng = item.partition("=")
        lo_t, colon, hi_t = rng.partition(":")
        if not eq or not colon:
            raise FitError(f"--bounds: '{item}' is not NAME=LO:HI")
        try:
            lo, hi = float(lo_t), float(hi_t)
        except ValueError:
            raise FitError(f"--bounds: '{item}': LO and HI must be numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise FitError(f"--bounds: '{item}': needs finite LO < HI")
        out[name.strip()] = (lo, hi)
    return out


def nominal_value(name: str, model: str, base: dict, table: dict) -> float:
    if name.startswith("masses["):
        i = int(name[7:-1])
        masses = base.get("masses", PRESET_MASSES[model])
        return float(masses[i])
    return float(base.get(name, table[name].default))


def parameter_space(model: str, base: dict, table: dict, names: Sequence[str],
                    bounds: dict[str, tuple[float, float]]) -> list[FitParam]:
    """The fitted parameters with their coordinates and bounds; FitError for an unknown name or empty bounds."""
    known = candidate_names(model, table)
    names = [n for n in names if n not in NOT_FITTED]  # profiled (core.delay_profile)
    for n in list(names) + list(bounds):
        if n not in known:
            why = f" ({NOT_FITTED[n]})" if n in NOT_FITTED else ""
            raise FitError(f"unknown parameter '{n}'{why}; fittable: {', '.join(known)}")
    out = []
    for n in names:
        if n.startswith("masses["):
            from ..robot_file import RobotParameter
            p = RobotParameter(n, 0.0, "kg", 0.1, 1000.0, "link mass")
        else:
            p = table[n]
        nom = nominal_value(n, model, base, table)
        lo, hi = p.min, p.max
        if n in bounds:
            lo, hi = max(lo, bounds[n][0]), min(hi, bounds[n][1])
            if not lo < hi:
                raise FitError(f"--bounds: {n}'s [{bounds[n][0]:g}, {bounds[n][1]:g}] is outside its physical range "
                               f"[{p.min:g}, {p.max:g}] {p.unit}")
        log = nom > 0 and n not in TYPICAL
        scale = TYPICAL.get(n, 1.0)
        if log:
            nom_in = min(max(nom, lo), hi)
            out.append(FitParam(n, nom_in, lo, hi, p.unit, True, 1.0))
        else:
            out.append(FitParam(n, nom, lo, hi, p.unit, False, scale))
    return out


def robot_with(base: dict, model: str, params: Sequence[FitParam], values: Sequence[float]) -> dict:
    """The base robot file with the parameters' values (link masses as the whole `masses` list)."""
    robot = dict(base)
    masses = None
    for p, v in zip(params, values):
        if p.name.startswith("masses["):
            if masses is None:
                masses = [float(m) for m in base.get("masses", PRESET_MASSES[model])]
            masses[int(p.name[7:-1])] = float(v)
        else:
            robot[p.name] = float(v)
    if masses is not None:
        robot["masses"] = masses
    return robot


class Problem:
    """The residuals of a set of recorded runs against the twin with parameters x, and their Jacobian."""

    def __init__(self, runs: Sequence[RecordedRun], model: str, base: dict, params: Sequence[FitParam],
                 replayer: Replayer, link_count: int, progress: Callable[[str], None] | None = None):
        self.runs = list(runs)
        self.model = model
        self.base = base
        self.params = list(params)
        self.replayer = replayer
        self.link_count = link_count
        self.keys = sensor_keys(link_count)
        self.progress = progress or (lambda s: None)
        q = {d.key: d.scale for d in signal_defs(link_count)}
        self.sigma: list[dict[str, float]] = []
        self.masks: list[dict[str, np.ndarray]] = []
        for r in self.runs:
            sig, msk = {}, {}
            for k in self.keys:
                noise = r.noise.get(k, 0.0)
                sig[k] = math.sqrt(q[k] ** 2 / 12.0 + noise ** 2)
                msk[k] = np.isfinite(r.series.values[k])
            self.sigma.append(sig)
            self.masks.append(msk)
        self._full_masks = [dict(m) for m in self.masks]
        self.horizon_s: float | None = None
        self.m = sum(int(m.sum()) for msk in self.masks for m in msk.values())
        self._cache: dict[bytes, list] = {}       # x -> its replays (the last few)
        self._res: dict[bytes, np.ndarray] = {}   # x -> its residuals under the current horizon
        self.evaluations = 0
        self.fd_scale = 1.0  # the Jacobian's steps, times FD_STEP_*: coarse steps see past the cost's ripples

    def set_horizon(self, horizon_s: float | None) -> None:
        """Fit the cycles before horizon_s only (None: every cycle): a short horizon first keeps the fit out of
        the minima that trajectories diverging late (a fall in one and not the other) make."""
        self.horizon_s = horizon_s
        self.masks = []
        for r, full in zip(self.runs, self._full_masks):
            keep = np.ones(r.series.cycles, dtype=bool) if horizon_s is None else r.series.t_s() < horizon_s
            self.masks.append({k: m & keep for k, m in full.items()})
        self.m = sum(int(m.sum()) for msk in self.masks for m in msk.values())
        self._res = {}  # the replays stay valid; the residuals are recomputed

    def values(self, x: np.ndarray) -> list[float]:
        return [p.from_x(float(xi)) for p, xi in zip(self.params, x)]

    def robot(self, x: np.ndarray) -> dict:
        return robot_with(self.base, self.model, self.params, self.values(x))

    def points(self, x: np.ndarray) -> list[dict]:
        robot = self.robot(x)
        return [make_point(robot, self.model, r.k_low, r.ts, r.k_high, r.series.cycles, r.series.period_s)
                for r in self.runs]

    def simulate(self, xs: Sequence[np.ndarray]) -> list[list[dict]]:
        """Each x's replay of every run: [{"result", "series"} or {"error"}] per x."""
        pts = [p for x in xs for p in self.points(x)]
        period = self.runs[0].series.period_s
        out = self.replayer.run(pts, self.link_count, period)
        n = len(self.runs)
        self.evaluations += len(xs)
        return [out[i * n:(i + 1) * n] for i in range(len(xs))]

    def aligned(self, i: int, sim: dict) -> dict[str, np.ndarray]:
        """Run i's replayed signals on its recorded cycles (a shorter replay held at its last value; a
        cycle without a frame held from the one before)."""
        n = self.runs[i].series.cycles
        out = {}
        s = as_series(sim["series"]) if "series" in sim else None
        for k in self.keys:
            v = np.full(n, np.nan) if s is None else s.values.get(k, np.full(0, np.nan))[:n]
            if len(v) < n:
                v = np.concatenate([v, np.full(n - len(v), v[-1] if len(v) else np.nan)])
            ok = np.isfinite(v)
            if not ok.all() and ok.any():  # forward fill
                idx = np.where(ok, np.arange(n), 0)
                np.maximum.accumulate(idx, out=idx)
                v = v[idx]
                first = int(np.argmax(ok))
                v[:first] = v[first]
            out[k] = v
        return out

    def blocks(self) -> np.ndarray:
        """Each residual's block (run, BLOCK_S of cycles), in residual_of's order."""
        parts = []
        for i, r in enumerate(self.runs):
            per_block = max(1, int(round(BLOCK_S / r.series.period_s)))
            cyc = np.arange(r.series.cycles) // per_block
            for k in self.keys:
                parts.append(i * 100000 + cyc[self.masks[i][k]])
        return np.concatenate(parts) if parts else np.zeros(0, dtype=int)

    def residual_of(self, sims: list[dict]) -> np.ndarray:
        parts = []
        for i, (r, sim) in enumerate(zip(self.runs, sims)):
            a = self.aligned(i, sim)
            for k in self.keys:
                m = self.masks[i][k]
                meas = r.series.values[k][m]
                simv = a[k][m]
                res = difference(k, simv, meas) / self.sigma[i][k]
                res = np.where(np.isfinite(res), res, 1e6)  # a replay that could not run or blew up
                parts.append(res)
        return np.concatenate(parts) if parts else np.zeros(0)

    def _key(self, x: np.ndarray) -> bytes:
        return np.asarray(x, dtype=np.float64).tobytes()

    def fun(self, x: np.ndarray) -> np.ndarray:
        key = self._key(x)
        if key not in self._res:
            self._res[key] = self.residual_of(self.sims(x))
            while len(self._res) > 64:
                self._res.pop(next(iter(self._res)))
        return self._res[key]

    def sims(self, x: np.ndarray) -> list[dict]:
        key = self._key(x)
        if key not in self._cache:
            self._cache[key] = self.simulate([x])[0]
            while len(self._cache) > 16:
                self._cache.pop(next(iter(self._cache)))
        return self._cache[key]

    def steps(self, x: np.ndarray) -> np.ndarray:
        h = np.empty(len(x))
        for j, p in enumerate(self.params):
            lo, hi = p.x_bounds()
            step = (FD_STEP_LOG if p.log else FD_STEP_LINEAR) * self.fd_scale
            h[j] = step if x[j] + step <= hi else -step
        return h

    def jac(self, x: np.ndarray) -> np.ndarray:
        t0 = time.monotonic()
        f0 = self.fun(x)
        h = self.steps(x)
        xs = []
        for j in range(len(x)):
            xj = np.array(x, dtype=np.float64)
            xj[j] += h[j]
            xs.append(xj)
        sims = self.simulate(xs)
        J = np.empty((len(f0), len(x)))
        for j, s in enumerate(sims):
            J[:, j] = (self.residual_of(s) - f0) / h[j]
        self.progress(f"Jacobian: {len(x) * len(self.runs)} replays in {time.monotonic() - t0:.1f} s")
        return J


@dataclass
class Analysis:
    names: list[str]
    cov_x: np.ndarray
    corr: np.ndarray
    std_x: np.ndarray
    singular_values: np.ndarray
    s2: float
    identifiable: list[bool]
    why: list[str] = field(default_factory=list)


BLOCK_S = 0.5  # the residuals' blocks for the covariance's robust part: they are correlated over this long


def analyse(params: Sequence[FitParam], x: np.ndarray, f: np.ndarray, J: np.ndarray,
            blocks: np.ndarray | None = None) -> Analysis:
    """Covariance at the optimum: the classical s^2 (J^T J)^-1 plus the block-robust (sandwich) one,
    (J^T J)^-1 (sum_b J_b^T r_b r_b^T J_b) (J^T J)^-1 over blocks of consecutive cycles of a run: the residuals
    are not white (the hip encoder's noise drives the firmware's loop, so a recorded trajectory departs from
    any replay over many cycles), and the classical interval alone would be many times too narrow."""
    m, p = J.shape
    chi2 = float(f @ f)
    s2 = max(1.0, chi2 / max(1, m - p))
    u, sv, vt = np.linalg.svd(J, full_matrices=False)
    tol = sv.max() * 1e-12 if len(sv) else 0.0
    inv = np.where(sv > tol, 1.0 / np.where(sv > tol, sv, 1.0) ** 2, 1e30)
    a_inv = (vt.T * inv) @ vt
    cov = s2 * a_inv
    if blocks is not None and len(blocks) == m:
        meat = np.zeros((p, p))
        for b in np.unique(blocks):
            g = J[blocks == b].T @ f[blocks == b]
            meat += np.outer(g, g)
        cov = cov + a_inv @ meat @ a_inv
    # never narrower than the finite difference the Jacobian was taken over: below its step the fit does not
    # resolve the cost (the replays' quantised, closed-loop signals make it rippled at small scales)
    # The correlation is the information's, (J^T J)^-1's: the floor would hide a collinear pair, and the robust
    # part, a sum of as many outer products as there are blocks, makes spurious ones when they are few.
    info_std = np.sqrt(np.maximum(np.diag(a_inv), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = a_inv / np.outer(info_std, info_std)
    floor = np.array([(FD_STEP_LOG if q.log else FD_STEP_LINEAR) / 1.96 for q in params])
    cov = cov + np.diag(floor ** 2)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = np.nan_to_num(corr, nan=0.0)
    np.fill_diagonal(corr, 1.0)
    corr = np.clip(corr, -1.0, 1.0)
    ident, why = [], []
    for j, prm in enumerate(params):
        half = 1.96 * std[j]
        if prm.log:
            rel = math.expm1(half) if half < 50 else math.inf
            ok = rel <= IDENT_REL
            why.append("" if ok else f"95 % interval ±{rel * 100:.0f} % (> {IDENT_REL * 100:.0f} %)"
                       if math.isfinite(rel) else "no effect on the signals")
        else:
            ok = half <= 1.0  # within one typical size
            why.append("" if ok else f"95 % interval ±{half * prm.scale:.3g} {prm.unit} (> {prm.scale:g})")
        ident.append(bool(ok))
    for j in range(p):
        for k in range(p):
            if j != k and ident[j] and abs(corr[j, k]) > IDENT_RHO and std[j] >= std[k] and not (
                    std[j] == std[k] and j < k):
                ident[j] = False
                why[j] = f"correlated with {params[k].name} (rho {corr[j, k]:+.3f})"
    if s2 > CHI2_POOR:
        ident = [False] * p
        why = [f"the fit does not explain the runs (reduced chi^2 {s2:.3g} > {CHI2_POOR:g}): no interval holds"] * p
    return Analysis([q.name for q in params], cov, corr, std, sv, s2, ident, why)


def _starts(params: Sequence[FitParam], x0: np.ndarray, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = [x0.copy()]
    for _ in range(max(0, n - 1)):
        x = x0.copy()
        for j, p in enumerate(params):
            lo, hi = p.x_bounds()
            x[j] = min(max(x0[j] + rng.uniform(-0.3, 0.3) * (1.0 if p.log else 3.0), lo), hi)
        out.append(x)
    return out


# The fit's horizons: the first cycles only, then longer, then every cycle (Problem.set_horizon).
HORIZONS_S = (0.5, 1.0, None)


def solve(problem: Problem, x0: np.ndarray, starts: int, seed: int, max_nfev: int,
          log: Callable[[str], None], horizons: Sequence[float | None] = HORIZONS_S) -> tuple[np.ndarray, float, dict]:
    """The best of the starts' bounded least squares (scipy's dogbox: the trust region's reflective scaling
    stalls at a parameter that starts on its bound, as a lag of 0 does), each over the growing horizons:
    (x, cost over every cycle, info)."""
    from scipy.optimize import least_squares
    lo = np.array([p.x_bounds()[0] for p in problem.params])
    hi = np.array([p.x_bounds()[1] for p in problem.params])
    best = None
    infos = []
    for i, xs in enumerate(_starts(problem.params, x0, starts, seed)):
        x = np.clip(xs, lo, hi)
        t0 = time.monotonic()
        nfev = 0
        for h in horizons:
            problem.set_horizon(h)
            r = least_squares(problem.fun, x, jac=problem.jac, bounds=(lo, hi), method="dogbox", x_scale=1.0,
                              max_nfev=max_nfev, ftol=1e-8, xtol=1e-8, gtol=1e-10)
            x = np.array(r.x)
            nfev += int(r.nfev)
            log(f"start {i + 1}/{starts}, horizon {'all' if h is None else f'{h:g} s'}: cost {float(r.cost):.6g} "
                f"after {r.nfev} evaluations")
        problem.set_horizon(None)
        f = problem.fun(x)
        cost = float(0.5 * f @ f)
        infos.append({"start": i, "cost": cost, "nfev": nfev, "wall_s": round(time.monotonic() - t0, 3)})
        if best is None or cost < best[1]:
            best = (x, cost)
    return best[0], best[1], {"starts": infos}


def progress_line(prog: str) -> Callable[[str], None]:
    def say(msg: str) -> None:
        print(f"{prog}: {msg}", file=sys.stderr, flush=True)
    return say
