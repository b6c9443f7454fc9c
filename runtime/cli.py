"""The ``roboadapt`` command.

Exit codes (one meaning each):

* 0 — success; for ``check``: every check holds.
* 1 — ``check``: a check does not hold (decided, and false).
* 2 — bad input: a description, scenario or argument is rejected (``path: reason`` on
  stderr), or an output path cannot be used (not a folder, holds files roboadapt did not
  write, missing or unwritable directory); nothing is written.
* 3 — internal error or exhausted resource: memory, recursion depth, a full disk, a time
  budget, an unexpected exception, or a ``check`` whose report has a check *not decided*
  (and none that fails).  Always one line on stderr; the traceback only with ``--debug``.
* 130 / 143 — interrupted by SIGINT / SIGTERM (partial output removed).

Nothing heavy (numpy, CasADi, pydantic) is imported until a subcommand runs, so ``--help``
and ``--version`` are fast.  Robot and scenario paths may be written ``bundled:NAME``
(``bundled:fourbar_arm``, ``bundled:scenarios/fourbar_slotine_li``): a file shipped with the
package, found from any directory.
"""
from __future__ import annotations

import argparse
import errno
import os
import sys
import tempfile
import time
from pathlib import Path

from roboadapt import __version__

BUNDLED = "bundled:"
_RESOURCE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.ENOMEM, errno.EMFILE, errno.ENFILE}


class UsageError(ValueError):
    """Bad input that is not a description problem: an argument or an output path (exit 2)."""


class ResourceError(RuntimeError):
    """An exhausted resource met while writing output (a full disk, a quota; exit 3)."""


class _Progress:
    """One line per stage on stderr (also when stderr is not a TTY); silent with ``--quiet``.

    The first line comes after the input is accepted: a rejected input gives only its
    ``error: path: reason`` lines."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, text: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:7.1f} s] {text}", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- paths


def bundled_root() -> Path:
    """The folder of the bundled robots and scenarios (package data ``roboadapt.robots``)."""
    from importlib.resources import files

    return Path(str(files("roboadapt.robots")))


def resolve_input(arg: str, what: str) -> Path:
    """A robot or scenario path; ``bundled:NAME`` is ``NAME[.yaml]`` in the bundled folder."""
    if not arg.startswith(BUNDLED):
        return Path(arg)
    name = arg[len(BUNDLED):].strip("/")
    root = bundled_root()
    parts = Path(name).parts
    if not name or ".." in parts or Path(name).is_absolute():
        raise UsageError(f"{arg}: expected bundled:NAME, e.g. bundled:fourbar_arm or "
                         "bundled:scenarios/fourbar_slotine_li")
    for cand in (root / name, root / f"{name}.yaml"):
        if cand.is_file():
            return cand
    sub = root / "scenarios" if what == "scenario" else root
    choices = sorted(p.relative_to(root).with_suffix("").as_posix() for p in sub.glob("*.yaml"))
    raise UsageError(f"{arg}: no such bundled {what} (choose from: {', '.join(choices)})")


def _print_warnings(robot) -> None:
    """What the description reader accepted but the user should see (``Robot.warnings``)."""
    for w in getattr(robot, "warnings", None) or ():
        print(f"warning: {w}", file=sys.stderr)


def _check_output_path(arg: str | None, flag: str) -> Path | None:
    """Fail before any work if an output file cannot be written where asked (exit 2)."""
    if not arg:
        return None
    p = Path(arg)
    if p.is_dir():
        raise UsageError(f"{flag} {arg}: is a folder, expected a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{flag} {arg}: no such directory {parent}")
    if p.exists() and not p.is_file():
        return p  # a device or a pipe (/dev/stdout, /dev/full): written directly
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{flag} {arg}: directory {parent} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise UsageError(f"{flag} {arg}: file is not writable")
    return p


def _os_error(err: OSError, what: str) -> Exception:
    reason = err.strerror or str(err)
    if err.errno in _RESOURCE_ERRNOS:
        return ResourceError(f"{what}: {reason}")
    return UsageError(f"{what}: {reason}")


def write_atomic(path: str | Path, write, flag: str = "output") -> Path:
    """Write a file through ``write(tmp_path)`` into a sibling temporary file, then rename it
    into place: a failure (full disk, signal) leaves no partial file and an existing file
    intact.  A device or a pipe (``/dev/stdout``) is written directly.  OSError becomes
    :class:`UsageError` (exit 2) or, for a full disk or a quota, :class:`ResourceError` (exit 3).
    """
    path = Path(path)
    if path.exists() and not path.is_file():
        try:
            write(path)
        except OSError as err:
            raise _os_error(err, f"{flag} {path}") from None
        return path
    parent = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.tmp-", suffix=path.suffix, dir=parent)
    except OSError as err:
        raise _os_error(err, f"{flag} {path}") from None
    os.close(fd)
    try:
        write(Path(tmp))
        if path.exists():
            os.chmod(tmp, path.stat().st_mode & 0o7777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
        tmp = None
    except OSError as err:
        raise _os_error(err, f"{flag} {path}") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def _write_text(path: Path, text: str, flag: str) -> Path:
    def write(p):
        with open(p, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            if p.is_file():
                os.fsync(f.fileno())
    return write_atomic(path, write, flag)


# ----------------------------------------------------------------------------- check


def _check(args) -> int:
    from roboadapt.symbolic.base_parameters import format_expression
    from roboadapt.symbolic.checks import check_model
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model

    say = _Progress(args.quiet)
    path = resolve_input(args.robot, "robot")
    from roboadapt.symbolic.mechanism_checks import check_main, is_mechanism_document

    if is_mechanism_document(path):   # robots tied to a crank or a contour (thesis ch. 8)
        return check_main(str(path), args.json)
    t0 = time.perf_counter()
    robot = load(path)
    _print_warnings(robot)
    say(f"check {path}: deriving the dynamics of {robot.name} ({robot.n} coordinates)")
    model = build_model(robot)
    t_build = time.perf_counter() - t0
    say(f"derived in {t_build:.2f} s; running the checks")

    def done(r):
        state = {True: "holds", False: "FAILS", None: "not decided"}.get(_holds(r), "not decided")
        secs = getattr(r, "seconds", None)
        say(f"check {r.name}: {state}" + (f" ({secs:.2f} s)" if isinstance(secs, (int, float)) else ""))

    results = check_model(model, progress=done)
    code = _check_code(results)
    ok = code == 0
    if args.json:
        import json

        doc = {
            "robot": robot.name, "dof": robot.n, "planar": robot.planar, "all_hold": ok,
            "undecided": [r.name for r in results if _holds(r) is None],
            "derivation_seconds": round(t_build, 3),
            "standard_parameters": [{"name": p.name, "nominal": p.nominal, "unknown": p.unknown,
                                     "expression": format_expression(p.expr)} for p in model.params],
            "checks": [r.as_dict() for r in results],
        }
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        return code
    print(f"{robot.name}: {robot.title or ''}".rstrip(": "))
    print(f"  {robot.n} coordinates ({', '.join(robot.coordinate_names)}), "
          f"{'planar' if robot.planar else 'spatial'}, {len(model.params)} standard parameters, "
          f"{len(model.unknown)} unknown; derived in {t_build:.2f} s")
    print()
    width = max(len(r.name) for r in results)
    for r in results:
        state = {True: "holds", False: "FAILS"}.get(_holds(r), "NOT DECIDED")
        print(f"  {state}  {r.name:<{width}}  [{r.method}]  {r.detail}")
    print()
    b = model.base
    print(f"  base parameters a ({b.m}, {b.method}; a = K pi_U, K printed with --json):")
    for name, expr, nom in zip(b.names, b.expressions, b.nominal):
        print(f"    {name} = {format_expression(expr)}    (nominal {nom:.6g})")
    print()
    print({0: "all checks hold", 1: "SOME CHECKS FAIL",
           3: "SOME CHECKS NOT DECIDED (a budget ran out; none fails)"}[code])
    return code


def _holds(r):
    """True, False, or None (not decided) — read defensively (``holds is None`` = undecided)."""
    h = getattr(r, "holds", None)
    return None if h is None else bool(h)


def _check_code(results) -> int:
    """0 every check holds; 1 one is decided false; 3 none fails but one is not decided."""
    states = [_holds(r) for r in results]
    if any(s is False for s in states):
        return 1
    if any(s is None for s in states):
        return 3
    return 0


# ----------------------------------------------------------------------------- generate


def _generate(args) -> int:
    from roboadapt.codegen.laws import check_combination

    if args.law in ("cartesian-a", "cartesian-b"):
        return _generate_cartesian(args)
    if args.task is not None:
        raise UsageError(f"--task: only the Cartesian laws (cartesian-a, cartesian-b) take a task, not {args.law!r}")
    if args.bundled:
        check_combination(args.law, args.adaptation)
        return _generate_bundled(args)
    from roboadapt.codegen.generate import check_out_dir, write_sources
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.mechanism import is_mechanism_document
    from roboadapt.symbolic.model import build_model

    say = _Progress(args.quiet)
    path = resolve_input(args.robot, "robot")
    if is_mechanism_document(path):   # a crank mechanism: the θ-space laws (thesis §8.2–8.3)
        return _generate_mechanism(args, path, say)
    check_combination(args.law, args.adaptation)
    robot = load(path)
    _print_warnings(robot)
    out = Path(args.out) if args.out else Path("generated") / robot.name
    out_abs = check_out_dir(out)  # refuse before the (long) derivation
    try:
        in_out = Path(os.getcwd()) == out_abs
    except OSError:
        in_out = False
    say(f"generate {path}: deriving the dynamics of {robot.name}")
    model = build_model(robot)
    files = write_sources(model, [(args.law, args.adaptation)], out, progress=lambda s: say(f"generating: {s}"))
    print(f"wrote {len(files)} files to {out}")
    if in_out:
        print("note: the current directory was replaced (renamed aside, then removed); "
              "run `cd .` to see the new files", file=sys.stderr)
    return 0


def _generate_cartesian(args) -> int:
    """``--law cartesian-a|cartesian-b --task BODY:x,y[,z]`` (thesis §3.7): the folder holds the usual
    kernels, plant and the joint-space slotine-li/gradient controller (the Makefile's example),
    plus ``<robot>_cartesian_<a|b>`` (see docs/cartesian.md)."""
    from roboadapt.codegen.cartesian_c import cartesian_sources, prefix
    from roboadapt.codegen.generate import check_out_dir, write_sources
    from roboadapt.symbolic.cartesian import CartesianModel, TaskError, parse_task
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model

    if args.bundled:
        raise UsageError("--bundled: regenerates the joint-space laws only; give ROBOT.yaml with a Cartesian law")
    from roboadapt.codegen.cartesian_c import cartesian_joint_sources, joint_adaptations, joint_prefix
    joint_ad = args.adaptation if args.adaptation in joint_adaptations() else None
    if args.adaptation not in ("none", "gradient") and (joint_ad is None or args.law != "cartesian-a"):
        if args.law == "cartesian-b" and joint_ad is not None:
            raise UsageError(f"--adaptation: {args.adaptation!r} is not available with cartesian-b, which adapts on the "
                             "task-space s by the gradient law ȧ = −ΓY_cᵀs_Δ (eq. 3-47; dead zone and bounds are "
                             "config fields); the joint-space adaptations run with cartesian-a (eq. 3-41)")
        raise UsageError(f"--adaptation: {args.adaptation!r} is not a Cartesian adaptation (gradient or none with "
                         f"either variant; with cartesian-a also {', '.join(joint_adaptations())})")
    if args.task is None:
        raise UsageError(f"--task: required by --law {args.law} (BODY:x,y[,z], a point in BODY's frame, e.g. link2:1,0)")
    say = _Progress(args.quiet)
    path = resolve_input(args.robot, "robot")
    robot = load(path)
    _print_warnings(robot)
    try:
        task = parse_task(robot, args.task)
    except TaskError as err:
        raise UsageError(str(err)) from None
    out = Path(args.out) if args.out else Path("generated") / robot.name
    check_out_dir(out)
    say(f"generate {path}: deriving the dynamics of {robot.name}")
    model = build_model(robot)
    try:
        cm = CartesianModel(model, task)
        if args.law == "cartesian-b":
            cm._need_square("--law cartesian-b", twist=True)
    except TaskError as err:
        raise UsageError(str(err)) from None
    if args.law == "cartesian-b":
        from roboadapt.symbolic.cartesian import prove, prove_any_n
        # the skew property of §3.7B for any n (free algebra), and for a Lagrangian position task
        # also the ring proofs of this robot's H_c, C_c and of the implemented form
        proofs = prove_any_n(cm) + (prove(cm) if model.lagrangian and not cm.orientation else [])
        for res in proofs:
            verdict = {True: "holds", False: "DOES NOT HOLD", None: "not decided"}[res.holds]
            say(f"proof {res.name}: {verdict} ({res.method})")
            if res.holds is not True:    # exit 1: a check does not hold; 3: it was not decided
                print(f"error: proof {res.name} {verdict} ({res.method}): {res.detail}; the generated law would "
                      "not be the thesis's, nothing written", file=sys.stderr)
                return 1 if res.holds is False else 3

    def extra():
        if joint_ad is not None:    # variant A through the joint-space controller of that adaptation
            return cartesian_joint_sources(cm, joint_ad), [
                f"cartesian-controller {joint_prefix(robot.name, joint_ad)}: law cartesian-a, adaptation {joint_ad} "
                f"(joint-space controller {robot.name}_slotine_li_{joint_ad.replace('-', '_')}), task {task.spec}"]
        return cartesian_sources(cm, args.law), [f"cartesian-controller {prefix(robot.name, args.law)}: law "
                                                 f"{args.law}, task {task.spec}"]
    laws = [("slotine-li", "gradient")] + ([("slotine-li", joint_ad)] if joint_ad else [])
    files = write_sources(model, laws, out, progress=lambda s: say(f"generating: {s}"), extra=extra)
    print(f"wrote {len(files)} files to {out}")
    return 0


def _generate_mechanism(args, path: Path, say) -> int:
    """``generate MECHANISM.yaml --law theta-adaptive|theta-computed-torque``: the generated C of
    :mod:`roboadapt.codegen.mechanism_c` into ``--out`` (default generated/<mechanism>)."""
    from roboadapt.codegen.generate import check_out_dir
    from roboadapt.codegen.mechanism_c import THETA_LAWS, MechanismCodegenError, write_mechanism
    from roboadapt.symbolic.mechanism import load

    mech0 = load(path)
    if any(k.kind == "contour" for k in mech0.constraints):     # §8.4.3: codegen/contour_c.py
        return _generate_contour(args, path, mech0, say)
    if args.law not in THETA_LAWS:
        raise MechanismCodegenError(f"--law: {args.law!r} is a free-motion law; {path.name} is a mechanism "
                                    f"(choose from: {', '.join(THETA_LAWS)})")
    if args.adaptation not in THETA_LAWS[args.law]:
        raise MechanismCodegenError(f"--adaptation: {args.adaptation!r} is not available with {args.law} "
                                    f"(choose from: {', '.join(THETA_LAWS[args.law])})")
    mech = load(path)
    out = Path(args.out) if args.out else Path("generated") / mech.name
    out_abs = check_out_dir(out)   # refuse before the derivation
    try:
        in_out = Path(os.getcwd()) == out_abs
    except OSError:
        in_out = False
    say(f"generate {path}: the integrated model of {mech.name}")
    files = write_mechanism(path, [(args.law, args.adaptation)], out, progress=lambda s: say(f"generating: {s}"),
                            mech=mech)
    print(f"wrote {len(files)} files to {out}")
    if in_out:
        print("note: the current directory was replaced (renamed aside, then removed); "
              "run `cd .` to see the new files", file=sys.stderr)
    return 0


def _generate_contour(args, path: Path, mech, say) -> int:
    """``generate MECHANISM.yaml --law contour-adaptive|contour-computed-torque`` for a contour mechanism:
    :mod:`roboadapt.codegen.contour_c` into ``--out`` (default generated/<mechanism>)."""
    from roboadapt.codegen.contour_c import CONTOUR_LAWS, write_contour
    from roboadapt.codegen.generate import check_out_dir
    from roboadapt.codegen.mechanism_c import MechanismCodegenError

    if args.law not in CONTOUR_LAWS:
        raise MechanismCodegenError(f"--law: {args.law!r} is not a contour law; {path.name} is a contour mechanism "
                                    f"(choose from: {', '.join(CONTOUR_LAWS)})")
    if args.adaptation != "none":
        raise MechanismCodegenError(f"--adaptation: {args.adaptation!r} is not available with {args.law} "
                                    "(the contour laws have their own gradient update; give none)")
    out = Path(args.out) if args.out else Path("generated") / mech.name
    check_out_dir(out)
    say(f"generate {path}: the contour model of {mech.name}")
    files = write_contour(path, [args.law], out, progress=lambda s: say(f"generating: {s}"))
    print(f"wrote {len(files)} files to {out}")
    return 0


def _generate_bundled(args) -> int:
    from roboadapt.codegen.generate import BUNDLED_LAWS, write_sources
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model

    say = _Progress(args.quiet)
    root = Path(args.root)
    robots = sorted((root / "robots").glob("*.yaml"))
    if not robots:
        raise UsageError(f"--root {root}: no robots/*.yaml here (give the repository root)")
    for path in robots:
        say(f"generate --bundled: {path.name}")
        robot = load(path)
        _print_warnings(robot)
        files = write_sources(build_model(robot), BUNDLED_LAWS, root / "generated" / robot.name,
                              progress=lambda s, r=robot.name: say(f"{r}: {s}"))
        print(f"{robot.name}: {len(files)} files")
    from roboadapt.codegen.mechanism_c import write_mechanism
    from roboadapt.symbolic.mechanism import load as load_mechanism

    for path in sorted((root / "robots" / "mechanisms").glob("*.yaml")):
        mech = load_mechanism(path)
        if any(k.kind == "contour" for k in mech.constraints):     # §8.4.3: both contour laws
            from roboadapt.codegen.contour_c import write_contour
            say(f"generate --bundled: mechanisms/{path.name}")
            files = write_contour(path, None, root / "generated" / mech.name,
                                  progress=lambda s, r=mech.name: say(f"{r}: {s}"))
            print(f"{mech.name}: {len(files)} files")
            continue
        say(f"generate --bundled: mechanisms/{path.name}")
        files = write_mechanism(path, None, root / "generated" / mech.name,
                                progress=lambda s, r=mech.name: say(f"{r}: {s}"), mech=mech)
        print(f"{mech.name}: {len(files)} files")
    return 0


# ----------------------------------------------------------------------------- simulate


def _simulate(args) -> int:
    from roboadapt.runtime import scenario as scenario_mod

    say = _Progress(args.quiet)
    outputs = {flag: _check_output_path(getattr(args, flag.lstrip("-")), flag) for flag in ("--json", "--log", "--plot")}
    path = resolve_input(args.scenario, "scenario")
    from roboadapt.runtime.mechanism_scenario import is_mechanism_scenario

    if is_mechanism_scenario(path):   # a crank mechanism in θ against MuJoCo (thesis ch. 8)
        return _simulate_mechanism(args, path, outputs, say)
    scn = scenario_mod.load(path, allow_long=args.allow_long)
    _print_warnings(scn.robot)
    lib = None
    if args.generated:
        say(f"checking {args.generated} against {scn.robot_path.name}")
        lib = _library_from(Path(args.generated), scn)
    from roboadapt.runtime.simulate import run

    say(f"running {scn.name} ({scn.doc.duration:g} s simulated; generating and compiling first if needed)")
    if args.engine == "c":     # the whole closed loop in one C call (runtime/compiled_loop.py)
        from roboadapt.runtime.compiled_loop import run_compiled
        res = run_compiled(scn, generated=Path(args.generated) if args.generated else None)
    elif args.engine == "continuous":
        from roboadapt.runtime.compiled_loop import run_continuous
        res = run_continuous(scn)
    else:
        res = run(scn, progress=sys.stderr.isatty() and not args.quiet, lib=lib)
    m = res.metrics
    if outputs["--json"]:
        import json
        _write_text(outputs["--json"], json.dumps(m, indent=2) + "\n", "--json")
    if outputs["--log"]:
        import numpy as np
        log_path = outputs["--log"]
        if log_path.suffix != ".npz" and not (log_path.exists() and not log_path.is_file()):
            log_path = log_path.with_name(log_path.name + ".npz")  # what numpy.savez does
        def write_log(p):
            with open(p, "wb") as f:
                np.savez_compressed(f, **res.log)
        write_atomic(log_path, write_log, "--log")
    if outputs["--plot"]:
        from roboadapt.runtime.plot import plot
        say(f"plotting to {outputs['--plot']}")
        write_atomic(outputs["--plot"], lambda p: plot(res.log, m, p), "--plot")
    print(f"{scn.name}: {m['law']} / {m['adaptation']} on {m['robot']}, {m['duration']} s at {m['controller_hz']:g} Hz")
    if m.get("diverged_at") is not None:
        print(f"  DIVERGED at t = {m['diverged_at']:.3f} s ({m['diverged_reason']}); metrics cover the run up to then")
    from roboadapt.runtime.simulate import summary_lines
    print("\n".join(summary_lines(m)))
    if m["final_a_hat"]:
        print("  final a_hat: " + ", ".join(f"{v:.4f}" for v in m["final_a_hat"]))
        print("  true a:      " + ", ".join(f"{v:.4f}" for v in m["a_true"]))
        print(f"  |a_hat - a| = {m['final_param_error_norm']:.4g}")
    return 0


def _simulate_mechanism(args, path: Path, outputs: dict, say) -> int:
    """``simulate`` on a mechanism scenario (runtime/mechanism_scenario.py): validate, run against
    MuJoCo, write --json/--log/--plot, print the summary."""
    from roboadapt.runtime import mechanism_scenario as ms

    if args.generated:
        raise UsageError("--generated: not used by a mechanism scenario (its engine is set by 'engine:' in the file)")
    overrides = {}
    if args.engine == "continuous":
        raise UsageError("--engine continuous: not available for a mechanism scenario (python or c)")
    if args.engine is not None:     # an explicit --engine overrides the file's 'engine:' either way
        overrides["engine"] = args.engine
    scn = ms.load(path, overrides=overrides, allow_long=args.allow_long)
    from roboadapt.runtime import contour_scenario as cs
    contour = isinstance(scn, cs.ContourScenario)      # §8.4.3 (runtime/contour_scenario.py)
    mod = getattr(scn, "module", None) or (cs if contour else ms)   # a plane contact: its own module
    say(f"running {scn.name} ({scn.doc.duration:g} s simulated at {scn.doc.rate:g} Hz against MuJoCo)")
    res = mod.run(scn)
    m = res.metrics
    log = mod.log_arrays(scn, res)
    if outputs["--json"]:
        import json
        _write_text(outputs["--json"], json.dumps(m, indent=2, default=float) + "\n", "--json")
    if outputs["--log"]:
        import numpy as np
        log_path = outputs["--log"]
        if log_path.suffix != ".npz" and not (log_path.exists() and not log_path.is_file()):
            log_path = log_path.with_name(log_path.name + ".npz")
        def write_log(p):
            with open(p, "wb") as f:
                np.savez_compressed(f, **log)
        write_atomic(log_path, write_log, "--log")
    if outputs["--plot"]:
        from roboadapt.runtime.mechanism_plot import plot as mplot
        say(f"plotting to {outputs['--plot']}")
        if contour:
            write_atomic(outputs["--plot"], lambda p: mod.plot(log, m, p, title=f"{scn.name} ({scn.law}, §8.4.3)"),
                         "--plot")
        else:
            write_atomic(outputs["--plot"], lambda p: mplot(log, m, p, title=f"{scn.name} ({scn.law} in θ)"),
                         "--plot")
    print("\n".join(mod.summary_lines(m)))
    return 0


def _library_from(folder: Path, scn):
    """The shared library built (by its Makefile) in a generated folder, or compiled here —
    after checking (its manifest) that the folder was generated from the scenario's robot
    description by this generator."""
    from roboadapt.codegen.generate import check_provenance
    from roboadapt.codegen.laws import c_name
    from roboadapt.runtime.build import build_shared, load as load_lib

    if folder.is_symlink() or not folder.is_dir():
        raise UsageError(f"--generated {folder}: not a folder")
    check_provenance(folder, scn.robot_path, f"--law {scn.law} --adaptation {scn.adaptation}")
    name = scn.robot.name
    prefix = c_name(name, scn.law, scn.adaptation)
    if not (folder / f"{prefix}.c").exists():
        raise UsageError(f"--generated {folder}: has no {prefix}.c (generate it with "
                         f"--law {scn.law} --adaptation {scn.adaptation})")
    lib_path = folder / f"lib{name}.so"
    if not lib_path.exists():
        lib_path = build_shared(folder, name)
    print(f"using {lib_path}")
    return load_lib(lib_path)


# ----------------------------------------------------------------------------- reproduce, examples


def _reproduce(args) -> int:
    from roboadapt.runtime.reproduce import reproduce

    say = _Progress(args.quiet)
    t0 = time.perf_counter()
    say(f"reproduce{' ' + args.only if args.only else ''}: running the studies' simulations "
        f"({args.workers or os.cpu_count() or 1} workers), then the figures and the report")
    try:
        summary = reproduce(Path(args.out), args.only, workers=args.workers, progress=say)
    except ValueError as err:
        if type(err) is ValueError:
            raise UsageError(str(err)) from None
        raise
    n_claims = sum(len(s["claims"]) for s in summary["studies"].values())
    n_hold = sum(c["holds"] for s in summary["studies"].values() for c in s["claims"])
    print(f"wrote {Path(args.out) / 'report.md'} ({len(summary['runs'])} runs, {n_hold}/{n_claims} claims hold, "
          f"{time.perf_counter() - t0:.0f} s)")
    return 0


def copy_examples(dest: str | Path) -> list[Path]:
    """Copy the bundled robots and scenarios into ``dest`` (absent or empty; created).

    Copied into a sibling temporary folder first, then renamed into place: an interruption
    leaves nothing half-copied.  Refuses a non-empty folder, a file or a symlink."""
    import shutil

    dest = Path(os.path.abspath(dest))
    if dest.is_symlink():
        raise UsageError(f"{dest}: is a symlink; give a folder")
    if dest.exists() and not dest.is_dir():
        raise UsageError(f"{dest}: exists and is not a folder")
    if dest.is_dir() and os.listdir(dest):
        raise UsageError(f"{dest}: is not empty; give an empty or new folder")
    if not dest.parent.is_dir():
        raise UsageError(f"{dest}: no such directory {dest.parent}")
    src = bundled_root()
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.tmp-", dir=dest.parent))
    try:
        shutil.copytree(src, tmp, dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "__init__.py"))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        os.rename(tmp, dest)  # onto nothing, or onto the empty folder
        tmp = None
    except OSError as err:
        raise _os_error(err, f"examples --copy {dest}") from None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return sorted(p for p in dest.rglob("*") if p.is_file())


def _examples(args) -> int:
    if args.copy:
        files = copy_examples(args.copy)
        print(f"copied {len(files)} files to {args.copy}: robots as {args.copy}/NAME.yaml, "
              f"scenarios in {args.copy}/scenarios/")
        return 0
    root = bundled_root()
    print(f"bundled robots and scenarios (in {root}); use them as bundled:NAME, or copy them with --copy DIR:")
    for p in sorted(root.rglob("*.yaml")):
        print(f"  bundled:{p.relative_to(root).with_suffix('').as_posix()}")
    return 0


# ----------------------------------------------------------------------------- main


def _parser() -> argparse.ArgumentParser:
    from roboadapt.codegen.laws import ADAPTATIONS, CONTROL_LAWS

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS,
                        help="no progress lines on stderr")
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="print the traceback of an internal error")
    parser = argparse.ArgumentParser(prog="roboadapt", description=__doc__.splitlines()[0], epilog=(
        "exit codes: 0 success, 1 a check does not hold, 2 bad input, 3 internal error or exhausted "
        "resource (or a check not decided). ROBOT and SCENARIO may be bundled:NAME "
        "(see `roboadapt examples`)."))
    parser.add_argument("--version", action="version", version=f"roboadapt {__version__}")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    parser.add_argument("--debug", action="store_true", help="print the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", parents=[common],
                       help="derive the dynamics of ROBOT.yaml and prove its structural properties")
    p.add_argument("robot", help="robot description (YAML, or bundled:NAME)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=_check)
    g = sub.add_parser("generate", parents=[common],
                       help="emit C for a control law (and adaptation) into generated/<robot>/")
    g.add_argument("robot", nargs="?", help="robot description (YAML, or bundled:NAME)")
    g.add_argument("--law", default="slotine-li", help="one of: " + ", ".join(CONTROL_LAWS)
                   + ", cartesian-a, cartesian-b (thesis §3.7, with --task)"
                   + "; for a MECHANISM.yaml (a crank): theta-adaptive, theta-computed-torque"
                   + "; (a contour): contour-adaptive, contour-computed-torque")
    g.add_argument("--task", help="Cartesian laws: the task point BODY:x,y[,z] in BODY's frame (e.g. link2:1,0)")
    g.add_argument("--adaptation", default="none", help="one of: " + ", ".join(ADAPTATIONS)
                   + " (theta-adaptive: gradient, composite-cg or none)")
    g.add_argument("--out", help="output directory (default generated/<robot>); replaced only if roboadapt wrote it")
    g.add_argument("--bundled", action="store_true",
                   help="regenerate generated/ for every robot in robots/ (the committed set)")
    g.add_argument("--root", default=".", help="repository root for --bundled")
    g.set_defaults(func=_generate)
    s = sub.add_parser("simulate", parents=[common], help="compile the generated C and run a closed-loop scenario")
    s.add_argument("scenario", help="scenario file (YAML, or bundled:scenarios/NAME)")
    s.add_argument("--json", help="write metrics JSON here")
    s.add_argument("--log", help="write the time histories (npz) here")
    s.add_argument("--plot", help="write a figure (PNG) here")
    s.add_argument("--generated", help="use the C generated (and built by its Makefile) in this folder; "
                                       "refused if generated from another description or generator")
    s.add_argument("--engine", choices=("python", "c", "continuous"), default=None,
                   help="python: the loop driven sample by sample from Python (default); c: the whole loop in "
                        "one C call (same log, bit for bit); continuous: the continuous-time closed loop as one "
                        "ODE (every law). A mechanism scenario takes python or c (default: its 'engine:' key)")
    s.add_argument("--allow-long", action="store_true",
                   help="lift the scenario's limits (max_samples, max_substeps, max_delay_samples)")
    s.set_defaults(func=_simulate)
    r = sub.add_parser("reproduce", parents=[common], help="run the thesis studies and write figures and a report")
    r.add_argument("--out", default="reproduction", help="output folder (default ./reproduction)")
    r.add_argument("--only", help="one study, e.g. 3.4.4, 3.4.5, 5.3-5.5, 6.6, 7.3 (prefix match)")
    r.add_argument("--workers", type=int, help="parallel processes (default: the number of cores)")
    r.set_defaults(func=_reproduce)
    for name, text in _DELEGATED_HELP.items():   # parsed by their own modules (see main)
        sub.add_parser(name, help=text, add_help=False)
    e = sub.add_parser("examples", parents=[common], help="list the bundled robots and scenarios, or copy them")
    e.add_argument("--copy", metavar="DIR", help="copy them into DIR (new or empty)")
    e.set_defaults(func=_examples)
    return parser


def _error_lines(err: BaseException) -> tuple[int, list[str]]:
    """(exit code, message lines) for an exception that ends a command."""
    from roboadapt._signals import Terminated

    gen = sys.modules.get("roboadapt.codegen.generate")  # only loaded modules can have raised
    laws = sys.modules.get("roboadapt.codegen.laws")
    mech_c = sys.modules.get("roboadapt.codegen.mechanism_c")
    bad_input = tuple(c for c in (UsageError, getattr(gen, "OutputError", None), getattr(gen, "ProvenanceError", None),
                                  getattr(laws, "LawError", None), getattr(mech_c, "MechanismCodegenError", None))
                      if c is not None)
    if isinstance(err, KeyboardInterrupt):
        return 130, ["interrupted (partial output removed)"]
    if isinstance(err, Terminated):
        return 128 + int(err.signum), ["terminated (partial output removed)"]
    if isinstance(err, bad_input):
        return 2, [str(err)]
    mod = type(err).__module__
    if isinstance(err, ValueError) and hasattr(err, "problems"):  # DescriptionError (robot or scenario)
        return 2, [f"{p}: {r}" if p else str(r) for p, r in err.problems]
    if isinstance(err, ValueError) and type(err).__name__ == "ExpressionError":
        return 2, [str(err)]
    if isinstance(err, ResourceError):
        return 3, [f"exhausted resource: {err}"]
    trig = sys.modules.get("roboadapt.symbolic.trigpoly")
    if trig is not None and isinstance(err, getattr(trig, "BudgetConfigError", ())):   # a bad ROBOADAPT_CHECK_*
        return 2, [str(err)]
    build = sys.modules.get("roboadapt.runtime.build")
    if build is not None and isinstance(err, build.BuildError):   # the compiler, or an untrusted cache
        return 3, [f"{'build cache' if isinstance(err, build.CacheError) else 'build'}: "
                   f"{str(err).splitlines()[0] if str(err) else type(err).__name__}"]
    if isinstance(err, MemoryError):
        return 3, ["exhausted resource: out of memory"]
    if isinstance(err, RecursionError):
        return 3, ["exhausted resource: recursion too deep (the description or expression nests too far)"]
    if isinstance(err, OSError) and err.errno in _RESOURCE_ERRNOS:
        return 3, [f"exhausted resource: {err.filename + ': ' if err.filename else ''}{err.strerror}"]
    text = str(err).splitlines()[0] if str(err) else ""
    where = f" ({mod})" if mod and not mod.startswith("builtins") else ""
    return 3, [f"internal error: {type(err).__name__}{where}: {text} (run with --debug for the traceback)"]


#: subcommands with their own argument parser: name -> (module, function)
_DELEGATED = {
    "excitation": ("roboadapt.runtime.excitation", "excitation_main"),
    "excite": ("roboadapt.runtime.excite", "excite_main"),
    "sweep": ("roboadapt.runtime.sweep", "sweep_main"),
}
_DELEGATED_HELP = {
    "excitation": "persistent excitation of a desired trajectory (thesis ch. 4)",
    "excite": "design an exciting periodic (Fourier) trajectory with IPOPT (§4.4)",
    "sweep": "run a gain/robustness sweep of a scenario on Dask",
}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    lead = 0                                   # global options may stand before the subcommand
    while lead < len(argv) and argv[lead] in ("--quiet", "--debug"):
        lead += 1
    if lead < len(argv) and argv[lead] in _DELEGATED:
        import importlib

        modname, fname = _DELEGATED[argv[lead]]
        rest = argv[lead + 1:] + (["--quiet"] if "--quiet" in argv[:lead] and argv[lead] == "sweep" else [])
        debug = "--debug" in rest or "--debug" in argv[:lead]
        try:
            return getattr(importlib.import_module(modname), fname)([a for a in rest if a != "--debug"])
        except BaseException as err:  # noqa: BLE001 — the same exit codes as the other commands
            if isinstance(err, SystemExit):
                raise
            code, lines = _error_lines(err)
            if debug:
                import traceback
                traceback.print_exc(file=sys.stderr)
            for line in lines:
                print(f"error: {line}", file=sys.stderr)
            return code
    parser = _parser()
    args = parser.parse_args(argv)
    args.quiet = bool(getattr(args, "quiet", False))
    args.debug = bool(getattr(args, "debug", False))
    if args.command == "generate" and not args.bundled and not args.robot:
        parser.error("generate needs ROBOT.yaml (or --bundled)")
    from contextlib import nullcontext

    from roboadapt._signals import cleanup_on_signals

    # SIGTERM removes partial output (temporary files and folders) as SIGINT does; not for
    # reproduce, whose process pool stops its workers with SIGTERM
    guard = nullcontext() if args.command == "reproduce" else cleanup_on_signals()
    try:
        with guard:
            code = args.func(args)
            sys.stdout.flush()  # a full disk under stdout is reported here, not at exit
        return code
    except BaseException as err:  # noqa: BLE001 — every failure becomes a documented exit code
        if isinstance(err, SystemExit):
            raise
        if isinstance(err, BrokenPipeError):  # `roboadapt ... | head`: the reader left
            try:
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            except OSError:
                pass
            return 141
        code, lines = _error_lines(err)
        if args.debug:
            import traceback
            traceback.print_exc(file=sys.stderr)
        for line in lines:
            print(f"error: {line}", file=sys.stderr)
        return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
