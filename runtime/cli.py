"""The ``roboadapt`` command.

Exit codes: 0 success (every check holds), 1 a check does not hold, 2 bad input
(the description is rejected; nothing is written).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from roboadapt.symbolic.base_parameters import format_expression
from roboadapt.symbolic.description import DescriptionError, load


def _check(args) -> int:
    from roboadapt.symbolic.checks import check_model
    from roboadapt.symbolic.model import build_model

    t0 = time.perf_counter()
    robot = load(args.robot)
    model = build_model(robot)
    t_build = time.perf_counter() - t0
    results = check_model(model)
    ok = all(r.holds for r in results)
    if args.json:
        doc = {
            "robot": robot.name, "dof": robot.n, "planar": robot.planar, "all_hold": ok,
            "derivation_seconds": round(t_build, 3),
            "standard_parameters": [{"name": p.name, "nominal": p.nominal, "unknown": p.unknown,
                                     "expression": format_expression(p.expr)} for p in model.params],
            "checks": [r.as_dict() for r in results],
        }
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0 if ok else 1
    print(f"{robot.name}: {robot.title or ''}".rstrip(": "))
    print(f"  {robot.n} coordinates ({', '.join(robot.coordinate_names)}), "
          f"{'planar' if robot.planar else 'spatial'}, {len(model.params)} standard parameters, "
          f"{len(model.unknown)} unknown; derived in {t_build:.2f} s")
    print()
    width = max(len(r.name) for r in results)
    for r in results:
        print(f"  {'holds' if r.holds else 'FAILS'}  {r.name:<{width}}  [{r.method}]  {r.detail}")
    print()
    b = model.base
    print(f"  base parameters a ({b.m}, {b.method}; a = K pi_U, K printed with --json):")
    for name, expr, nom in zip(b.names, b.expressions, b.nominal):
        print(f"    {name} = {format_expression(expr)}    (nominal {nom:.6g})")
    print()
    print("all checks hold" if ok else "SOME CHECKS FAIL")
    return 0 if ok else 1


def _generate(args) -> int:
    from roboadapt.codegen.generate import write_sources
    from roboadapt.codegen.laws import LawError, check_combination
    from roboadapt.symbolic.model import build_model

    try:
        check_combination(args.law, args.adaptation)
    except LawError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.bundled:
        return _generate_bundled(args)
    robot = load(args.robot)
    out = Path(args.out) if args.out else Path("generated") / robot.name
    files = write_sources(build_model(robot), [(args.law, args.adaptation)], out)
    print(f"wrote {len(files)} files to {out}")
    return 0


def _generate_bundled(args) -> int:
    from roboadapt.codegen.generate import BUNDLED_LAWS, write_sources
    from roboadapt.symbolic.model import build_model

    root = Path(args.root)
    for path in sorted((root / "robots").glob("*.yaml")):
        robot = load(path)
        files = write_sources(build_model(robot), BUNDLED_LAWS, root / "generated" / robot.name)
        print(f"{robot.name}: {len(files)} files")
    return 0


def _simulate(args) -> int:
    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.runtime.simulate import run

    scn = scenario_mod.load(args.scenario, allow_long=args.allow_long)
    lib = None
    if args.generated:
        lib = _library_from(Path(args.generated), scn)
    res = run(scn, progress=sys.stderr.isatty() and not args.quiet, lib=lib)
    m = res.metrics
    if args.json:
        Path(args.json).write_text(json.dumps(m, indent=2) + "\n")
    if args.log:
        np.savez_compressed(args.log, **res.log)
    if args.plot:
        from roboadapt.runtime.plot import plot
        plot(res.log, m, args.plot)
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


def _reproduce(args) -> int:
    from roboadapt.runtime.reproduce import reproduce

    t0 = time.perf_counter()
    try:
        summary = reproduce(Path(args.out), args.only, workers=args.workers)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    n_claims = sum(len(s["claims"]) for s in summary["studies"].values())
    n_hold = sum(c["holds"] for s in summary["studies"].values() for c in s["claims"])
    print(f"wrote {Path(args.out) / 'report.md'} ({len(summary['runs'])} runs, {n_hold}/{n_claims} claims hold, "
          f"{time.perf_counter() - t0:.0f} s)")
    return 0


def _library_from(folder: Path, scn):
    """The shared library built (by its Makefile) in a generated folder, or compiled here."""
    from roboadapt.codegen.laws import c_name
    from roboadapt.runtime.build import build_shared, load as load_lib

    name = scn.robot.name
    prefix = c_name(name, scn.law, scn.adaptation)
    if not (folder / f"{prefix}.c").exists():
        raise DescriptionError([("--generated", f"{folder} has no {prefix}.c (generate it with "
                                 f"--law {scn.law} --adaptation {scn.adaptation})")])
    lib_path = folder / f"lib{name}.so"
    if not lib_path.exists():
        lib_path = build_shared(folder, name)
    print(f"using {lib_path}")
    return load_lib(lib_path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="roboadapt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="derive the dynamics of ROBOT.yaml and prove its structural properties")
    p.add_argument("robot", help="robot description (YAML)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=_check)
    from roboadapt.codegen.laws import ADAPTATIONS, CONTROL_LAWS
    g = sub.add_parser("generate", help="emit C for a control law (and adaptation) into generated/<robot>/")
    g.add_argument("robot", nargs="?", help="robot description (YAML)")
    g.add_argument("--law", default="slotine-li", help="one of: " + ", ".join(CONTROL_LAWS))
    g.add_argument("--adaptation", default="none", help="one of: " + ", ".join(ADAPTATIONS))
    g.add_argument("--out", help="output directory (default generated/<robot>)")
    g.add_argument("--bundled", action="store_true",
                   help="regenerate generated/ for every robot in robots/ (the committed set)")
    g.add_argument("--root", default=".", help="repository root for --bundled")
    g.set_defaults(func=_generate)
    s = sub.add_parser("simulate", help="compile the generated C and run a closed-loop scenario")
    s.add_argument("scenario", help="scenario file (YAML)")
    s.add_argument("--json", help="write metrics JSON here")
    s.add_argument("--log", help="write the time histories (npz) here")
    s.add_argument("--plot", help="write a figure (PNG) here")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--generated", help="use the C generated (and built by its Makefile) in this folder")
    s.add_argument("--allow-long", action="store_true",
                   help="lift the scenario's limits (max_samples, max_substeps, max_delay_samples)")
    s.set_defaults(func=_simulate)
    r = sub.add_parser("reproduce", help="run the thesis studies and write figures and a report")
    r.add_argument("--out", default="reproduction", help="output folder (default ./reproduction)")
    r.add_argument("--only", help="one study, e.g. 3.4.4, 3.4.5, 5.3-5.5, 6.6, 7.3 (prefix match)")
    r.add_argument("--workers", type=int, help="parallel processes (default: the number of cores)")
    r.set_defaults(func=_reproduce)
    args = parser.parse_args(argv)
    if args.command == "generate" and not args.bundled and not args.robot:
        parser.error("generate needs ROBOT.yaml (or --bundled)")
    try:
        return args.func(args)
    except (DescriptionError, FileExistsError) as err:
        if isinstance(err, FileExistsError):
            print(f"error: {err}", file=sys.stderr)
            return 2
        for path, reason in err.problems:
            print(f"error: {path}: {reason}" if path else f"error: {reason}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
