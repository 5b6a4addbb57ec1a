"""Design optimisation: objectives and constraints on the design metrics, nominal or robust.

The design variables are varied fields with ranges (``--vary beam.width=8um:12um``,
:func:`beamgyro.design.fields.parse_vary`); the optimiser works on the unit cube and maps it
onto the ranges. Every population is evaluated through the one design engine
(:func:`beamgyro.design.engine.run_designs`: dask.distributed, a local cluster by default;
``scheduler="synchronous"`` in this process).

Optimisers (pymoo, not written here; the optional ``optimize`` extra,
``pip install 'beamgyro[optimize]'``, :mod:`beamgyro._core.extras`): one objective -> a
genetic algorithm
(:class:`pymoo.algorithms.soo.nonconvex.ga.GA`), several -> NSGA-II
(:class:`pymoo.algorithms.moo.nsga2.NSGA2`) and its Pareto front. Constraints
(``pull_in_margin>=2``, ``tuning_voltage<=15V``; :func:`beamgyro.design.spec.
parse_constraint`) are pymoo inequality constraints ``g(x) <= 0`` in the metric's unit,
scaled by the limit; a design whose metric fails (NaN) violates them. An objective is
minimised; ``max:NAME`` maximises it.

Robust optimisation (``robust=N``): each candidate is evaluated on the same ``N`` tolerance
samples (common random numbers: fixed seed, the process model of
:mod:`beamgyro.design.process` about the candidate's nominal geometry). The objective is then
the 95th percentile of a minimised metric (5th of a maximised one) over the samples, and the
constraints become one: the fraction of samples meeting every constraint (the yield) must be
at least ``min_yield``. The objective ``yield`` maximises that fraction itself.

With several objectives the design written out (``best``) is the front's compromise: the
point nearest the ideal point in objectives normalised to [0, 1] over the front.

Re-tuning (``retune=True``, ``optimize --retune``): every candidate (and every tolerance
sample of a robust run) is evaluated with its drive DC set to its own tuning voltage
(:func:`beamgyro.design.metrics.retuned`), so ``pull_in_margin`` is the margin at the
voltage the design will run at; the chosen ``device`` (``--out BEST.toml``) carries that
tuned drive DC. Without it every candidate keeps the base device's ``operation.drive_dc``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from beamgyro._core.extras import require_extra
from beamgyro._core.result import Result
from beamgyro._core.units import short_repr
from beamgyro.design.fields import Vary, apply_changes, parse_vary
from beamgyro.design.process import Tolerance, changes_from_factors, factor_matrix, parse_tolerances
from beamgyro.design.spec import Constraint, parse_constraint
from beamgyro.device import Device, DeviceError

__all__ = ["Objective", "OptimizeOptions", "OptimizeResult", "optimize", "parse_objective"]

#: name of the robust objective "fraction of tolerance samples meeting every constraint"
YIELD = "yield"
#: least yield of a robust run unless the objective is the yield (:class:`OptimizeOptions`)
DEFAULT_MIN_YIELD = 0.9


@dataclass(frozen=True)
class Objective:
    """A metric to minimise (``sense=1``) or maximise (``sense=-1``).

    Attributes
    ----------
    metric : canonical metric name, or ``"yield"`` (the robust yield).
    sense : +1 to minimise, −1 to maximise.
    """

    metric: str
    sense: int = 1

    @property
    def label(self) -> str:
        """``min:NAME`` / ``max:NAME``."""
        return f"{'min' if self.sense > 0 else 'max'}:{self.metric}"


def parse_objective(text: str) -> Objective:
    """``NAME``, ``min:NAME`` or ``max:NAME`` (``yield``: the robust yield, maximised).

    Parameters
    ----------
    text : str
        The objective (a bare ``NAME`` is minimised).

    Returns
    -------
    Objective
        The canonical metric and its sense.
    """
    from beamgyro.design.metrics import resolve_metrics

    if not isinstance(text, str) or not text.strip():
        raise DeviceError(f"--objective = {short_repr(text)}: must be a metric name, "
                          "min:NAME or max:NAME")
    head, sep, name = text.strip().partition(":")
    if not sep:
        head, name = "min", head
    if head not in ("min", "max"):
        raise DeviceError(f"--objective = {short_repr(text)}: must be NAME, min:NAME or "
                          "max:NAME")
    if name == YIELD:
        return Objective(YIELD, -1)
    return Objective(resolve_metrics(name, "--objective")[0], 1 if head == "min" else -1)


@dataclass(frozen=True)
class OptimizeOptions:
    """Settings of :func:`optimize`.

    Attributes
    ----------
    population : candidates per generation (>= 4).
    generations : number of generations (>= 1).
    seed : seed of the optimiser and of the robust tolerance samples.
    robust : N tolerance samples per candidate (0: nominal optimisation).
    min_yield : least yield of a robust run, in (0, 1]; None (default): 0.9, or no floor
        when an objective is the yield itself (maximising it; a floor it cannot reach would
        leave no feasible design, issue 22).
    """

    population: int = 16
    generations: int = 10
    seed: int = 0
    robust: int = 0
    min_yield: float | None = None

    def __post_init__(self) -> None:
        for name, low in (("population", 4), ("generations", 1), ("robust", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise DeviceError(f"{name} = {v!r}: must be an integer >= {low}")
        if self.min_yield is not None and not 0.0 < self.min_yield <= 1.0:
            raise DeviceError(f"min_yield = {self.min_yield!r}: must be in (0, 1]")

    def yield_floor(self, objectives: Sequence[Objective]) -> float:
        """The least yield a robust candidate must reach (:attr:`min_yield` resolved)."""
        if self.min_yield is not None:
            return self.min_yield
        return 0.0 if any(o.metric == YIELD for o in objectives) else DEFAULT_MIN_YIELD


@dataclass(frozen=True, eq=False, repr=False)
class OptimizeResult(Result):
    """Result of :func:`optimize`.

    ``best``: field -> SI value of the chosen design, ``device`` that design; ``metrics``: its
    nominal metrics (the objectives' and constraints' metrics, their units); ``objective``:
    objective label -> value that was optimised (a percentile or the yield when robust);
    ``constraints``: the constraints at the nominal design, each with ``value`` and ``met``;
    ``pareto``: the nondominated designs (fields and objective values) of a
    multi-objective run; ``evaluations``: designs evaluated.

    Attributes
    ----------
    varies : the design variables.
    objectives : objective labels (``min:NAME`` / ``max:NAME``).
    best : field -> SI value of the chosen design (empty when none was found).
    device : the chosen design (None when none was found).
    metrics : its nominal metrics (the objectives', constraints' and report metrics).
    objective : objective label -> the optimised value (a percentile or the yield when
        robust).
    constraints : the constraints at the nominal chosen design, each with ``value`` and
        ``met``.
    pareto : the nondominated designs (``fields``, ``objectives``) of a multi-objective run.
    pareto_objectives : (n_front, n_objectives) objective values of ``pareto``.
    evaluations : designs evaluated.
    robust : tolerance samples per candidate (0: nominal).
    success, message : False when interrupted, when no feasible design was found, when
        the chosen design violates a constraint at its nominal value (nominal runs) or
        cannot be tuned (``retune``).
    reasons : metric -> why it failed at the chosen design.
    history : (n_batches, 2) convergence record: designs evaluated so far and the best
        feasible value of the first objective after each population (NaN while none is
        feasible; a percentile or the yield when robust).
    retune : whether each design's drive DC was set to its own tuning voltage (``device``
        then carries the tuned drive DC).
    """

    varies: tuple[Vary, ...]
    objectives: tuple[str, ...]
    best: dict[str, float]
    device: Device | None
    metrics: dict[str, float]
    objective: dict[str, float]
    constraints: list[dict[str, Any]]
    pareto: list[dict[str, Any]]
    pareto_objectives: np.ndarray
    evaluations: int
    robust: int
    success: bool
    message: str
    reasons: dict[str, str] = field(default_factory=dict)
    history: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    retune: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``best``, ``objective``, ``constraints``, ``metrics``, ``pareto``,
        ``retune``, ``drive_dc_v`` (of the chosen device), ..."""
        return {"best": dict(self.best), "objective": dict(self.objective),
                "retune": self.retune,
                "drive_dc_v": None if self.device is None else self.device.operation.drive_dc,
                "constraints": list(self.constraints), "metrics": dict(self.metrics),
                "reasons": dict(self.reasons), "pareto": list(self.pareto),
                "varies": [v.to_dict() for v in self.varies],
                "objectives": list(self.objectives), "evaluations": self.evaluations,
                "robust": self.robust, "success": self.success, "message": self.message,
                "history": [{"evaluations": int(n), "best": float(b)} for n, b in self.history]}

    def to_xarray(self):  # -> xarray.Dataset
        """The Pareto set (one point for one objective) over ``point``: the varied fields
        and the objective values; the convergence record over ``batch``."""
        from beamgyro._core.serialize import dataset, var
        from beamgyro.design.fields import field_long_name, field_unit

        pts = self.pareto or [{"fields": self.best, "objectives": self.objective}]
        data = {}
        for v in self.varies:
            data[v.field] = var("point", [p["fields"][v.field] for p in pts],
                                field_unit(v.field), field_long_name(v.field))
        for k in self.objectives:
            data[f"objective:{k}"] = var("point", [p["objectives"][k] for p in pts], "1"
                                         if k.endswith(YIELD) else _unit(k.split(":")[-1]),
                                         f"optimised value of {k}")
        if len(self.history):
            first = self.objectives[0]
            data["history_evaluations"] = var("batch", self.history[:, 0], "1",
                                              "designs evaluated so far")
            data["history_best"] = var("batch", self.history[:, 1], "1" if first.endswith(YIELD)
                                       else _unit(first.split(":")[-1]),
                                       f"best feasible {first} so far")
        return dataset(data, attrs={"evaluations": self.evaluations, "robust": self.robust,
                                    "success": self.success, "message": self.message,
                                    "best_device": "" if self.device is None
                                    else self.device.to_toml()})


def _unit(metric: str) -> str:
    from beamgyro.design.metrics import METRICS

    return METRICS[metric].unit if metric in METRICS else "1"


class _Evaluator:
    """Population -> (objectives F, constraints G) through the engine."""

    def __init__(self, base: Device, varies: Sequence[Vary], objectives: Sequence[Objective],
                 constraints: Sequence[Constraint], options: OptimizeOptions,
                 tolerances: Sequence[Tolerance], engine: Mapping[str, Any]) -> None:
        self.base, self.varies, self.objectives = base, list(varies), list(objectives)
        self.constraints, self.options, self.engine = list(constraints), options, engine
        self.tolerances = list(tolerances)
        names = [o.metric for o in objectives if o.metric != YIELD]
        names += [c.metric for c in constraints]
        self.metrics = list(dict.fromkeys(names)) or ["pull_in_margin"]
        self.deviations = (factor_matrix([t.factor for t in self.tolerances], options.robust,
                                         options.seed) if options.robust else None)
        self.evaluations = 0
        self.best = math.inf  # best feasible minimised value of the first objective so far
        self.history: list[tuple[int, float]] = []

    def fields(self, u: np.ndarray) -> dict[str, float]:
        return {v.field: float(v.scale(float(np.clip(ui, 0.0, 1.0))))
                for v, ui in zip(self.varies, u, strict=True)}

    def designs(self, u: np.ndarray) -> list[dict[str, float]]:
        nominal = self.fields(u)
        if self.deviations is None:
            return [nominal]
        try:
            dev = apply_changes(self.base, nominal)
        except DeviceError:
            return [nominal] * self.options.robust  # fails alike in the engine
        return [nominal | ch for ch in changes_from_factors(dev, self.tolerances,
                                                            self.deviations)]

    def __call__(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from beamgyro.design.engine import run_designs

        per = [self.designs(u) for u in pop]
        flat = [d for ds in per for d in ds]
        ds = run_designs(self.base, flat, self.metrics, **self.engine)
        if not bool(ds.attrs.get("success", 1)) and ds.attrs.get("interrupted", 0):
            raise KeyboardInterrupt
        self.evaluations += len(flat)
        vals = {m: np.asarray(ds[m].values, dtype=float) for m in self.metrics}
        m = len(per[0])
        f_out = np.empty((len(pop), len(self.objectives)))
        n_g = len(self.constraints) + 1 if m == 1 else 2
        g_out = np.empty((len(pop), n_g))
        for i in range(len(pop)):
            sl = slice(i * m, (i + 1) * m)
            ok = np.ones(m, dtype=bool)
            for c in self.constraints:
                ok &= c.passes(vals[c.metric][sl])
            for j, o in enumerate(self.objectives):
                if o.metric == YIELD:
                    f = -float(np.mean(ok))
                else:
                    y = vals[o.metric][sl]
                    y = y[np.isfinite(y)]
                    q = 95.0 if o.sense > 0 else 5.0
                    f = (o.sense * float(np.percentile(y, q) if m > 1 else y[0])
                         if y.size else math.inf)
                f_out[i, j] = f if math.isfinite(f) else 1e30
            finite = all(np.all(np.isfinite(vals[o.metric][sl])) for o in self.objectives
                         if o.metric != YIELD)
            g_finite = -1.0 if finite else 1.0
            if m == 1:
                gs = [float(c.violation(vals[c.metric][sl])[0]) / max(abs(c.limit), 1e-30)
                      for c in self.constraints]
                g_out[i] = [min(g, 1e30) for g in gs] + [g_finite]
            else:
                g_out[i] = [self.options.yield_floor(self.objectives) - float(np.mean(ok)),
                            g_finite]
        feasible = np.all(g_out <= 0.0, axis=1)
        if feasible.any():
            self.best = min(self.best, float(f_out[feasible, 0].min()))
        sense = self.objectives[0].sense
        self.history.append((self.evaluations,
                             sense * self.best if math.isfinite(self.best) else math.nan))
        return f_out, g_out


def optimize(base: Device, varies: Sequence[Vary | str], objectives: Sequence[str | Objective],
             constraints: Sequence[str | Constraint] = (), options: OptimizeOptions | None = None,
             tolerances: Sequence[str | Tolerance] | None = None, *,
             report_metrics: Sequence[str] | None = None, **engine: Any) -> OptimizeResult:
    """Optimise the varied fields of ``base`` (module doc).

    Parameters
    ----------
    base : Device
        Start design: the fields not varied keep its values.
    varies : sequence of Vary or 'FIELD=LO:HI'
        The design variables and their ranges.
    objectives : sequence of str or Objective
        ``NAME`` / ``min:NAME`` / ``max:NAME`` (``yield`` with ``robust``).
    constraints : sequence of str or Constraint
        ``name>=value[unit]`` / ``name<=value[unit]``.
    options : OptimizeOptions, optional
        Population, generations, seed, robust samples, minimum yield (defaults when None).
    tolerances : sequence of str or Tolerance, optional
        Tolerances of a robust run (default
        :data:`beamgyro.design.montecarlo.DEFAULT_TOLERANCES`).
    report_metrics : sequence of str, optional
        Extra metrics reported at the chosen design.
    **engine
        ``scheduler``, ``workers``, ``progress``, ``retune`` of :func:`run_designs`
        (``retune``: module doc).

    Returns
    -------
    OptimizeResult
        The chosen design, its metrics and constraints, and the Pareto front of a
        multi-objective run.
    """
    require_extra("pymoo", "optimize", "optimize (pymoo's GA / NSGA-II)")
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    options = OptimizeOptions() if options is None else options
    vs = [v if isinstance(v, Vary) else parse_vary(v) for v in varies]
    if not vs:
        raise DeviceError("--vary: at least one design variable FIELD=LO:HI is required")
    if len({v.field for v in vs}) != len(vs):
        raise DeviceError("--vary: each field at most once")
    objs = [o if isinstance(o, Objective) else parse_objective(o) for o in objectives]
    if not objs:
        raise DeviceError("--objective: at least one objective is required")
    if any(o.metric == YIELD for o in objs) and not options.robust:
        raise DeviceError("--objective = yield: needs --robust N (tolerance samples)")
    cons = [c if isinstance(c, Constraint) else parse_constraint(c) for c in constraints]
    retune = bool(engine.get("retune", False))
    if retune:
        from beamgyro.design.engine import check_retune

        check_retune([{v.field: v.low} for v in vs])
    tols: list[Tolerance] = []
    if options.robust:
        from beamgyro.design.montecarlo import DEFAULT_TOLERANCES

        tols = parse_tolerances(list(tolerances or DEFAULT_TOLERANCES), base)
    ev = _Evaluator(base, vs, objs, cons, options, tols, engine)

    class _Problem(Problem):
        def __init__(self) -> None:
            n_g = len(cons) + 1 if not options.robust else 2
            super().__init__(n_var=len(vs), n_obj=len(objs), n_ieq_constr=n_g, xl=0.0, xu=1.0)

        def _evaluate(self, x: np.ndarray, out: dict, *args: Any, **kwargs: Any) -> None:
            out["F"], out["G"] = ev(np.atleast_2d(x))

    if len(objs) == 1:
        from pymoo.algorithms.soo.nonconvex.ga import GA

        algorithm = GA(pop_size=options.population, eliminate_duplicates=True)
    else:
        from pymoo.algorithms.moo.nsga2 import NSGA2

        algorithm = NSGA2(pop_size=options.population, eliminate_duplicates=True)
    message = "ok"
    try:
        res = minimize(_Problem(), algorithm, ("n_gen", options.generations),
                       seed=options.seed, verbose=False)
    except KeyboardInterrupt:
        res = None
        message = "interrupted: no result (the optimisation was stopped)"
    if res is None or res.X is None:
        if res is not None:
            message = "no feasible design found (every candidate violates a constraint)"
        return OptimizeResult(tuple(vs), tuple(o.label for o in objs), {}, None, {}, {}, [],
                              [], np.empty((0, len(objs))), ev.evaluations, options.robust,
                              False, message, history=np.array(ev.history).reshape(-1, 2),
                              retune=retune)
    xs = np.atleast_2d(res.X)
    fs = np.atleast_2d(res.F)
    choice = 0
    if len(objs) > 1 and len(xs) > 1:
        lo, hi = fs.min(axis=0), fs.max(axis=0)
        norm = (fs - lo) / np.where(hi > lo, hi - lo, 1.0)
        choice = int(np.argmin(np.linalg.norm(norm, axis=1)))
    labels = tuple(o.label for o in objs)

    def objective_values(f: np.ndarray) -> dict[str, float]:
        return {lab: float(o.sense * fv) for lab, o, fv in zip(labels, objs, f, strict=True)}

    best = ev.fields(xs[choice])
    device = apply_changes(base, best)
    from beamgyro.design.metrics import evaluate, retuned

    untunable = ""
    if retune:
        try:
            device, _ = retuned(device)
        except DeviceError as exc:
            untunable = str(exc)
    names = list(dict.fromkeys([*ev.metrics, *(report_metrics or ())]))
    names = [n for n in names if n != YIELD]
    rec = evaluate(device, names, retune=bool(untunable))
    cons_out = [{**c.to_dict(), "value": rec.values[c.metric],
                 "met": bool(c.passes([rec.values[c.metric]])[0])} for c in cons]
    pareto = []
    if len(objs) > 1:
        pareto = [{"fields": ev.fields(x), "objectives": objective_values(f)}
                  for x, f in zip(xs, fs, strict=True)]
    ok = all(c["met"] for c in cons_out) or bool(options.robust)
    if not ok:
        message = "the chosen design violates a constraint at its nominal value"
    if untunable:
        ok, message = False, f"the chosen design cannot be tuned ({untunable})"
    pf = np.array([[p["objectives"][k] for k in labels] for p in pareto]) if pareto \
        else np.empty((0, len(objs)))
    return OptimizeResult(tuple(vs), labels, best, device, dict(rec.values),
                          objective_values(fs[choice]), cons_out, pareto, pf,
                          ev.evaluations, options.robust, ok, message, dict(rec.reasons),
                          np.array(ev.history).reshape(-1, 2), retune)
