"""``roboadapt sweep SWEEP.yaml``: gain and robustness sweeps on Dask.

A sweep is a base scenario plus **axes**, each of which sets one or more values of the
scenario document (by dotted path, with ``[i]`` for list items)::

    name: fourbar_gamma_lambda
    base: ../scenarios/thesis/s3_4_4_adaptive.yaml   # relative to this file
    axes:
      - {path: gains.Gamma, values: [0.01, 0.03, 0.1]}            # a grid axis
      - {path: gains.Lambda, linspace: [2, 40, 20]}                # start, stop, count
      - {path: gains.Kd, logspace: [0.1, 10, 5]}                   # geometric grid
      - {path: plant.payload.mass, uniform: [0, 5]}                # a random axis
      - {path: plant.payload.com[0], normal: [0, 0.02]}            # mean, standard deviation
      - {path: sensors.velocity_noise, choice: [0, 0.01, 0.1]}
      - {name: controller, values: [{law: slotine-li, adaptation: gradient},
                                    {law: computed-torque, adaptation: none}]}   # several paths at once
      - {name: cx, uniform: [-0.03, 0.03]}                         # a variable only (no path)
    derive:              # values computed from named axes (whitelist grammar, no eval)
      plant.parameters.mx_load: mass*cx
    samples: 1000        # random draws per grid point (required when an axis is random)
    seed: 0              # of the random draws
    metrics: [peak_error_deg, rms_error_deg, final_error_deg, final_param_error_norm]
    set: {duration: 3}   # fixed overrides applied to every point

Points are the Cartesian product of the grid axes, times ``samples`` draws of the random
axes (numpy's ``default_rng(seed)``, drawn in point order, so the same file always gives the
same points). Every point is validated as a scenario **before anything is scheduled**: one
invalid point rejects the sweep with ``points[k] (axis values): path: reason`` and exit 2.

Each point runs in a Dask task. By default the command starts a local cluster
(``dask.distributed.LocalCluster``, one single-threaded worker process per core); with
``--scheduler ADDRESS`` it connects to a running cluster, e.g. one started with the standard
commands ``dask scheduler`` on one machine and ``dask worker tcp://HOST:8786`` on each of the
others. Workers need roboadapt installed and the sweep's files (the robot description and
scenario) at the same paths, as Dask clusters usually have (a shared file system or the same
checkout everywhere). Each worker process builds the symbolic model and compiles the
generated library once per robot/law/adaptation (the build cache is keyed by the sources), then
runs its points.

A point that diverges, or that fails, is a row with its reason (``status`` = ``ok``,
``diverged`` or ``failed``, ``reason``, ``diverged_at``), never a crash of the sweep. Rows
carry ``point`` (an id made from the axis values and the draw index), the axis values (one
column per axis path), the kept metrics (per-joint metrics as ``<metric>[j]`` columns, and
``<metric>_max`` = the largest magnitude over the joints) and ``wall_s``. They are written to
a Parquet table (``--out``, default ``<sweep name>.parquet`` next to the current directory);
``--resume`` keeps the rows already there and runs only the missing points. ``--plot PNG``
draws heat maps over the first two grid axes (peak, RMS and final error, ‖â − a‖) or, for
random sweeps, the distribution of the largest peak error.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roboadapt.symbolic.description import DescriptionError, load_yaml, read_text

#: the metrics a row can keep (runtime.simulate.metrics; *_m for prismatic coordinates)
KNOWN_METRICS = {f"{k}_{u}" for k in ("peak_error", "peak_abs_error", "rms_error", "final_error",
                                      "final_window_max_abs_error") for u in ("deg", "m")} | {
    "peak_torque", "final_param_error_norm", "final_a_hat", "a_true"}
DEFAULT_METRICS = ("peak_error_deg", "rms_error_deg", "final_error_deg", "final_param_error_norm")
RANDOM_KINDS = ("uniform", "loguniform", "normal", "choice")
GRID_KINDS = ("values", "linspace", "logspace")
_PATH_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?)*$")
_KEYS = {"name", "base", "axes", "samples", "seed", "metrics", "set", "engine", "derive"}


@dataclass
class Axis:
    label: str                 # column name: the path, or the axis name for multi-path axes
    kind: str                  # values | linspace | logspace | uniform | loguniform | normal | choice
    spec: object
    path: str | None = None    # where the value goes (None: several paths, or a variable only)
    name: str | None = None    # the variable name in `derive` expressions

    @property
    def random(self) -> bool:
        return self.kind in RANDOM_KINDS

    def grid(self) -> list:
        if self.kind == "values":
            return list(self.spec)
        a, b, k = self.spec
        return list(np.linspace(a, b, int(k)) if self.kind == "linspace" else np.geomspace(a, b, int(k)))

    def draw(self, rng):
        if self.kind == "uniform":
            return float(rng.uniform(*self.spec))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.spec[0]), math.log(self.spec[1]))))
        if self.kind == "normal":
            return float(rng.normal(*self.spec))
        return self.spec[int(rng.integers(len(self.spec)))]


@dataclass
class Sweep:
    name: str
    path: Path
    base_path: Path
    base: dict
    axes: list[Axis]
    samples: int
    seed: int
    metrics: tuple
    fixed: dict = field(default_factory=dict)
    engine: str = "auto"
    derive: dict = field(default_factory=dict)     # path -> parsed expression in axis names


def _looks_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file (its points are validated by :func:`points`)."""
    path = Path(path)
    raw = load_yaml(read_text(path), path.name)
    problems: list[tuple[str, str]] = []
    if not isinstance(raw, dict):
        raise DescriptionError([("<document>", "expected a mapping at the top level")])
    for k in raw:
        if k not in _KEYS:
            problems.append((str(k), "unknown key"))
    if "base" not in raw or not isinstance(raw.get("base"), str):
        problems.append(("base", "required: the base scenario file"))
        raise DescriptionError(problems)
    base_path = (path.parent / raw["base"]).resolve()
    if not base_path.is_file():
        raise DescriptionError(problems + [("base", f"no such file {raw['base']!r}")])
    base = load_yaml(read_text(base_path), base_path.name)
    if not isinstance(base, dict):
        raise DescriptionError([("base", "the base scenario is not a mapping")])
    axes: list[Axis] = []
    rax = raw.get("axes")
    if not isinstance(rax, list) or not rax:
        problems.append(("axes", "required: a non-empty list of axes"))
        rax = []
    for i, a in enumerate(rax):
        where = f"axes[{i}]"
        if not isinstance(a, dict):
            problems.append((where, "expected a mapping"))
            continue
        kinds = [k for k in (*GRID_KINDS, *RANDOM_KINDS) if k in a]
        extra = set(a) - {"path", "name", *GRID_KINDS, *RANDOM_KINDS}
        if extra:
            problems.append((f"{where}.{sorted(extra)[0]}", "unknown key"))
        if len(kinds) != 1:
            problems.append((where, f"needs exactly one of {', '.join(GRID_KINDS + RANDOM_KINDS)}"))
            continue
        kind, spec = kinds[0], a[kinds[0]]
        label = a.get("path") if "path" in a else a.get("name")
        if not isinstance(label, str):
            problems.append((where, "needs a path (or, for values that set several paths, a name)"))
            continue
        if "path" in a and not (isinstance(a["path"], str) and _PATH_RE.match(a["path"])):
            problems.append((f"{where}.path", f"not a dotted path: {a['path']!r}"))
        if "name" in a and not (isinstance(a["name"], str) and re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", a["name"])):
            problems.append((f"{where}.name", "an identifier"))
            continue
        multi = kind == "values" and isinstance(spec, list) and spec and all(isinstance(v, dict) for v in spec)
        if "path" not in a and multi:
            for v in spec:
                for p_ in v:
                    if not isinstance(p_, str) or not _PATH_RE.match(p_):
                        problems.append((f"{where}.values", f"not a dotted path: {p_!r}"))
        if kind in ("values", "choice"):
            if not isinstance(spec, list) or not spec:
                problems.append((f"{where}.{kind}", "expected a non-empty list"))
                continue
        elif kind in ("linspace", "logspace"):
            if not (isinstance(spec, list) and len(spec) == 3 and all(_num(x) for x in spec)
                    and float(spec[2]).is_integer() and spec[2] >= 1):
                problems.append((f"{where}.{kind}", "expected [start, stop, count]"))
                continue
            if kind == "logspace" and not (spec[0] > 0 and spec[1] > 0):
                problems.append((f"{where}.{kind}", "start and stop must be positive"))
                continue
        else:
            if not (isinstance(spec, list) and len(spec) == 2 and all(_num(x) for x in spec)):
                problems.append((f"{where}.{kind}", "expected two numbers"))
                continue
            if kind in ("uniform", "loguniform") and not spec[0] < spec[1]:
                problems.append((f"{where}.{kind}", "expected low < high"))
            if kind == "loguniform" and not spec[0] > 0:
                problems.append((f"{where}.{kind}", "low must be positive"))
            if kind == "normal" and not spec[1] >= 0:
                problems.append((f"{where}.{kind}", "the standard deviation must be non-negative"))
        if kind in ("values", "choice") and any(isinstance(v, str) and _looks_number(v) for v in spec):
            problems.append((f"{where}.{kind}", "a number written as text (YAML reads 1.0e6 as a string: "
                                                "write 1.0e+6)"))
        if kind in ("values", "choice") and not multi and not all(
                _num(v) or isinstance(v, (str, list)) for v in spec):
            problems.append((f"{where}.{kind}", "values must be numbers, strings, lists or mappings of paths"))
        axes.append(Axis(label, kind, spec, a.get("path"), a.get("name")))
    labels = [a.label for a in axes]
    for lab in {x for x in labels if labels.count(x) > 1}:
        problems.append(("axes", f"{lab!r} appears twice"))
    random = any(a.random for a in axes)
    samples = raw.get("samples", 1 if not random else None)
    if random and not (isinstance(samples, int) and not isinstance(samples, bool) and samples >= 1):
        problems.append(("samples", "required with random axes: a positive integer"))
        samples = 1
    elif not random and samples != 1 and "samples" in raw:
        problems.append(("samples", "only with random axes"))
    seed = raw.get("seed", 0)
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        problems.append(("seed", "a non-negative integer"))
    metrics = raw.get("metrics", list(DEFAULT_METRICS))
    if not (isinstance(metrics, list) and metrics and all(isinstance(m, str) for m in metrics)):
        problems.append(("metrics", "a list of metric names"))
        metrics = list(DEFAULT_METRICS)
    for i, name in enumerate(metrics):
        if name not in KNOWN_METRICS:
            problems.append((f"metrics[{i}]", f"unknown metric {name!r} (one of: {', '.join(sorted(KNOWN_METRICS))})"))
    fixed = raw.get("set", {}) or {}
    if not isinstance(fixed, dict) or not all(isinstance(k, str) and _PATH_RE.match(k) for k in fixed):
        problems.append(("set", "a mapping of dotted paths to values"))
        fixed = {}
    derive = {}
    names = [a.name for a in axes if a.name]
    rd = raw.get("derive", {}) or {}
    if not isinstance(rd, dict):
        problems.append(("derive", "a mapping of dotted paths to expressions"))
        rd = {}
    from roboadapt.symbolic import expressions as ex
    for p_, text in rd.items():
        if not (isinstance(p_, str) and _PATH_RE.match(p_)):
            problems.append(("derive", f"not a dotted path: {p_!r}"))
            continue
        try:
            derive[p_] = ex.parse(text, names)
        except ex.ExpressionError as err:
            problems.append((f"derive.{p_}", f"invalid expression: {err}"))
    engine = raw.get("engine", "auto")
    if engine not in ("auto", "c", "python"):
        problems.append(("engine", "one of auto, c, python"))
    n_points = 1
    for a in axes:
        if not a.random:
            n_points *= len(a.spec) if a.kind == "values" else int(a.spec[2])
    n_points *= samples or 1
    if n_points > MAX_POINTS:
        problems.append(("axes", f"{n_points} points is more than the limit of {MAX_POINTS}"))
    if problems:
        raise DescriptionError(problems)
    name = str(raw.get("name") or path.stem)
    if not re.match(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$", name):
        raise DescriptionError([("name", "a plain file name (letters, digits, _ . -): it names the output table")])
    return Sweep(name, path, base_path, base, axes, samples, seed,
                 tuple(metrics), fixed, engine, derive)


#: the largest sweep accepted (points); a documented limit against a typo like samples: 1e9
MAX_POINTS = 1_000_000


def _set(doc: dict, dotted: str, value):
    """Set ``doc[a][b][i]`` for the path ``a.b[i]``, creating mappings on the way."""
    parts = dotted.split(".")
    cur = doc
    for k, part in enumerate(parts):
        m = re.match(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$", part)
        key, idx = m.group(1), m.group(2)
        last = k == len(parts) - 1
        if idx is None:
            if last:
                cur[key] = value
            else:
                if not isinstance(cur.get(key), dict):
                    cur[key] = {}
                cur = cur[key]
        else:
            seq = cur.get(key)
            if not isinstance(seq, list) or int(idx) >= len(seq):
                raise KeyError(f"{dotted}: {'.'.join(parts[:k] + [key])} has no item {idx}")
            if last:
                seq[int(idx)] = value
            else:
                if not isinstance(seq[int(idx)], dict):
                    raise KeyError(f"{dotted}: item {idx} is not a mapping")
                cur = seq[int(idx)]


def _plain(v):
    """JSON/Parquet-friendly value (numpy scalars to Python)."""
    if isinstance(v, np.generic):
        return v.item()
    return v


def points(sweep: Sweep) -> list[dict]:
    """Every point: ``{"point": id, "values": {label: value}, "sets": {path: value}}``."""
    grid_axes = [a for a in sweep.axes if not a.random]
    rand_axes = [a for a in sweep.axes if a.random]
    rng = np.random.default_rng(sweep.seed)
    out = []
    for combo in itertools.product(*[a.grid() for a in grid_axes]):
        for s in range(sweep.samples):
            values, sets = {}, {}
            for a, v in zip(grid_axes, combo):
                values[a.label] = _plain(v)
            for a in rand_axes:
                values[a.label] = _plain(a.draw(rng))
            for a in sweep.axes:
                v = values[a.label]
                if a.path:
                    sets[a.path] = v
                elif isinstance(v, dict):
                    sets.update(v)
            if sweep.derive:
                from roboadapt.symbolic.description import float_value
                env = {a.name: values[a.label] for a in sweep.axes if a.name and _num(values[a.label])}
                for p_, node in sweep.derive.items():
                    sets[p_] = float_value(node, env)
            # the id covers what the point runs: the whole scenario document (base, set, derive,
            # axes) and the engine, so a --resume after editing the sweep or its base reruns it
            key = json.dumps({"values": values, "draw": s if rand_axes else None, "engine": sweep.engine,
                              "doc": point_document(sweep, sets)}, sort_keys=True, default=str)
            out.append({"point": hashlib.sha256(key.encode()).hexdigest()[:16], "values": values, "sets": sets})
    return out


def point_document(sweep: Sweep, sets: dict) -> dict:
    doc = copy.deepcopy(sweep.base)
    for p_, v in {**sweep.fixed, **sets}.items():
        _set(doc, p_, v)
    return doc


def validate_points(sweep: Sweep, pts: list[dict]) -> None:
    """Validate every point as a scenario (before anything is scheduled), including what needs the
    robot's model: the m-sized gains and bounds, and the plant's true parameters (the model is
    derived once per robot)."""
    from dataclasses import replace

    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.runtime.simulate import controller_config, plant_parameters
    from roboadapt.symbolic.model import build_model

    robots: dict = {}
    models: dict = {}
    for k, pt in enumerate(pts):
        where = f"points[{k}] ({', '.join(f'{a}={v}' for a, v in pt['values'].items())})"
        try:
            doc = point_document(sweep, pt["sets"])
            scn = scenario_mod.from_document(doc, sweep.base_path, robots)
            model = models.get(scn.robot_path)
            if model is None:
                model = models[scn.robot_path] = build_model(scn.robot)
            # estimates from a previous run (from_scenario) are not run here; the rest is the same
            light = scn if not isinstance(scn.doc.initial_estimates, dict) else replace(
                scn, doc=scn.doc.model_copy(update={"initial_estimates": "zero"}))
            controller_config(light, model)
            plant_parameters(model, scn)
        except KeyError as err:
            raise DescriptionError([(where, str(err.args[0]))]) from None
        except (ValueError, ZeroDivisionError, OverflowError) as err:
            raise DescriptionError([(where, f"derive: {err}")]) from None
        except DescriptionError as err:
            raise DescriptionError([(f"{where}: {p_}", r) for p_, r in err.problems]) from None


# ---------------------------------------------------------------------------- the worker side

_MODELS: dict = {}     # per worker process: symbolic models, by the content of the robot's files
_ROBOTS: dict = {}     # per worker process: loaded descriptions, likewise


def _robot_digest(base_path: str, doc: dict) -> str:
    """SHA-256 over the robot description a point uses and the URDF it imports: a long-lived
    worker never reuses a model after the files change."""
    from roboadapt.codegen.generate import description_inputs, sha256_file
    robot_path = (Path(base_path).parent / str(doc.get("robot", ""))).resolve()
    try:
        return "|".join(f"{label}:{sha256_file(f)}" for _, label, f in description_inputs(robot_path))
    except (OSError, DescriptionError, ValueError):
        return f"unreadable:{robot_path}"     # from_document then reports the problem


def _run(scn, model, engine: str):
    """One point: the whole loop in C (``engine`` c, or auto when the compiled loop supports the
    scenario), else the Python-driven loop."""
    from roboadapt.runtime.simulate import run
    if engine == "python":
        return run(scn, model=model)
    from roboadapt.runtime.compiled_loop import run_compiled
    try:
        return run_compiled(scn, model=model)
    except DescriptionError:
        if engine == "c":
            raise
        return run(scn, model=model)      # e.g. a fourier trajectory or the MuJoCo plant


def run_point(base_path: str, doc: dict, metrics: tuple, engine: str = "auto") -> dict:
    """Run one point (in a worker process); never raises: a failure is a row with its reason."""
    t0 = time.perf_counter()
    row: dict = {"status": "ok", "reason": None, "diverged_at": None}
    try:
        from roboadapt.runtime import scenario as scenario_mod
        from roboadapt.symbolic.model import build_model

        key = _robot_digest(base_path, doc)
        scn = scenario_mod.from_document(doc, base_path, _ROBOTS.setdefault(key, {}))
        model = _MODELS.get(key)
        if model is None:
            model = _MODELS[key] = build_model(scn.robot)
        res = _run(scn, model, engine)
        m = res.metrics
        if m.get("diverged_at") is not None:
            row.update(status="diverged", reason=m.get("diverged_reason"), diverged_at=m["diverged_at"])
        for name in metrics:
            if name not in m:
                row[name] = None
                continue
            v = m[name]
            if isinstance(v, (list, tuple, np.ndarray)):
                arr = np.asarray(v, dtype=float)
                for j, x in enumerate(arr):
                    row[f"{name}[{j}]"] = float(x)
                row[f"{name}_max"] = float(np.max(np.abs(arr))) if arr.size else None
            else:
                row[name] = None if v is None else float(v)
    except Exception as err:  # a failing point is a row, never a crash of the sweep
        row.update(status="failed", reason=f"{type(err).__name__}: {err}".splitlines()[0])
    row["wall_s"] = time.perf_counter() - t0
    return row


def _rows_for(sweep: Sweep, pts: list[dict], results: list[dict]) -> list[dict]:
    rows = []
    for pt, res in zip(pts, results):
        row = {"point": pt["point"]}
        for lab, v in pt["values"].items():
            row[lab] = json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else v
        row.update(res)
        rows.append(row)
    return rows


def run_sweep(sweep: Sweep, out: Path, scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, progress: bool = True, log=print):
    """Validate every point, run the missing ones on Dask, write the Parquet table; returns it
    as a pandas DataFrame."""
    import pandas as pd

    try:
        pts = points(sweep)
    except (KeyError, ValueError, ZeroDivisionError, OverflowError) as err:
        raise DescriptionError([("derive", f"cannot evaluate: {err}")]) from None
    validate_points(sweep, pts)
    done = None
    if resume and out.exists():
        done = pd.read_parquet(out)
        done = done[done["point"].isin({p_["point"] for p_ in pts})]     # rows of points no longer in the sweep go
        finished = set(done["point"])
        todo = [p_ for p_ in pts if p_["point"] not in finished]
    else:
        todo = pts
    log(f"sweep {sweep.name}: {len(pts)} points, {len(pts) - len(todo)} already done, {len(todo)} to run")
    results: list[dict] = []
    if todo:
        from dask.distributed import Client, LocalCluster, as_completed

        cluster = None
        if scheduler:
            client = Client(scheduler)
        else:
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        try:
            log(f"  on {len(client.scheduler_info()['workers'])} Dask workers ({scheduler or 'local cluster'})")
            docs = [point_document(sweep, p_["sets"]) for p_ in todo]
            futs = [client.submit(run_point, str(sweep.base_path), d, sweep.metrics, sweep.engine, pure=False)
                    for d in docs]
            index = {f.key: i for i, f in enumerate(futs)}
            results = [None] * len(futs)
            bar = None
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=len(futs), desc=sweep.name, unit="pt")
            for f in as_completed(futs):
                results[index[f.key]] = f.result()
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    table = pd.DataFrame(_rows_for(sweep, todo, results))
    if done is not None and len(done):
        table = pd.concat([done, table], ignore_index=True) if len(table) else done
    order = {p_["point"]: i for i, p_ in enumerate(pts)}
    table = table.assign(_order=table["point"].map(order)).sort_values("_order").drop(columns="_order")
    table = table.reset_index(drop=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        table.to_parquet(tmp, index=False)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
    return table


def _tick(v) -> str:
    return f"{v:.3g}" if _num(v) else str(v)


def plot_sweep(table, sweep: Sweep, png: Path) -> bool:
    """Heat maps over the first two grid axes, or the distribution of peak errors; False (and no
    file) when no point produced a metric to plot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = [a for a in sweep.axes if not a.random and a.label in table.columns]
    ok = table[table["status"] == "ok"]
    panels = [c for c in ("peak_error_deg_max", "rms_error_deg_max", "final_error_deg_max",
                          "final_param_error_norm") if c in table.columns and table[c].notna().any()]
    if not panels:
        return False
    if len(grid) >= 2 and not any(a.random for a in sweep.axes):
        xa, ya = grid[0].label, grid[1].label
        xs, ys = sorted(set(table[xa])), sorted(set(table[ya]))
        fig, axs = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
        for ax, col in zip(axs[0], panels):
            Z = np.full((len(ys), len(xs)), np.nan)
            for _, r in ok.iterrows():
                Z[ys.index(r[ya]), xs.index(r[xa])] = r[col]
            im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [_tick(x) for x in xs], rotation=90, fontsize=6)
            ax.set_yticks(range(len(ys)), [_tick(y) for y in ys], fontsize=6)
            ax.set_xlabel(xa)
            ax.set_ylabel(ya)
            ax.set_title(col, fontsize=9)
            fig.colorbar(im, ax=ax)
        bad = table[table["status"] != "ok"]
        if len(bad):
            fig.suptitle(f"{sweep.name}: {len(bad)} point(s) diverged or failed (blank cells)", fontsize=9)
    else:
        fig, ax = plt.subplots(figsize=(5, 3.6))
        col = "peak_error_deg_max" if "peak_error_deg_max" in ok.columns else panels[0]
        ax.hist(ok[col].dropna(), bins=40, color="tab:blue")
        ax.set_xlabel(col)
        ax.set_ylabel("points")
        ax.set_title(f"{sweep.name}: {len(ok)} of {len(table)} points ok", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return True


def _check_outputs(paths) -> None:
    """Before any work: each output is a file name in an existing folder (not a folder itself)."""
    problems = []
    for flag, p in paths:
        if p.is_dir():
            problems.append((flag, f"{p} is a folder, expected a file name"))
        elif not (p.parent if str(p.parent) else Path(".")).is_dir():
            problems.append((flag, f"{p}: no such directory {p.parent}"))
    if problems:
        raise DescriptionError(problems)


def sweep_main(argv: list[str] | None = None) -> int:
    """``roboadapt sweep``: exit 0 when the sweep ran (diverging/failing points are rows),
    2 when the sweep file or a point is invalid (nothing is scheduled)."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="roboadapt sweep", description="run a gain/robustness sweep on Dask")
    ap.add_argument("sweep", help="sweep file (YAML)")
    ap.add_argument("--out", help="Parquet table to write (default: <name>.parquet)")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    ap.add_argument("--workers", type=int, help="local cluster: worker processes (default: one per core)")
    ap.add_argument("--resume", action="store_true", help="keep the rows of --out and run only missing points")
    ap.add_argument("--plot", help="write heat maps / the distribution of peak errors (PNG) here")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    try:
        sweep = load_sweep(args.sweep)
        out = Path(args.out) if args.out else Path(f"{sweep.name}.parquet")
        _check_outputs([("--out", out)] + ([("--plot", Path(args.plot))] if args.plot else []))
        table = run_sweep(sweep, out, args.scheduler, args.workers, args.resume, progress=not args.quiet,
                          log=lambda s: print(s, file=sys.stderr))
    except DescriptionError as err:
        for p_, r in err.problems:
            print(f"error: {p_}: {r}" if p_ else f"error: {r}", file=sys.stderr)
        return 2
    counts = table["status"].value_counts().to_dict()
    print(f"wrote {out}: {len(table)} rows ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))})")
    if args.plot:
        if plot_sweep(table, sweep, Path(args.plot)):
            print(f"wrote {args.plot}")
        else:
            print(f"no plot: no point produced a metric to plot ({args.plot} not written)", file=sys.stderr)
    return 0
