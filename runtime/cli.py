"""The ``roboadapt`` command.

Exit codes: 0 success (every check holds), 1 a check does not hold, 2 bad input
(the description is rejected; nothing is written).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

from symbolic.base_parameters import format_expression
from symbolic.description import DescriptionError, load


def _check(args) -> int:
    from symbolic.checks import check_model
    from symbolic.model import build_model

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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="roboadapt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="derive the dynamics of ROBOT.yaml and prove its structural properties")
    p.add_argument("robot", help="robot description (YAML)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=_check)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DescriptionError as err:
        for path, reason in err.problems:
            print(f"error: {path}: {reason}" if path else f"error: {reason}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
