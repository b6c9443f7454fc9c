"""The ``roboadapt`` command: exit codes, messages instead of tracebacks, I/O failures,
lazy imports, --version, progress lines, pickling across reproduce's pool, bundled:NAME."""
from __future__ import annotations

import errno
import json
import os
import pickle
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import roboadapt
from roboadapt.runtime import cli
from roboadapt.runtime.cli import main

ROOT = Path(__file__).resolve().parents[1]
ONE = ROOT / "robots" / "one_link.yaml"
BAD = ROOT / "tests" / "data" / "bad" / "negative_mass.yaml"


def _run(*args, cwd=None, stdout=subprocess.PIPE):
    return subprocess.run([sys.executable, "-m", "roboadapt", *args], cwd=cwd, stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=300)


# --------------------------------------------------------------------------- version, help, imports


def test_version_matches_the_package_metadata(capsys):
    with pytest.raises(SystemExit) as ex:
        main(["--version"])
    assert ex.value.code == 0
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert capsys.readouterr().out.strip() == f"roboadapt {version}" == f"roboadapt {roboadapt.__version__}"


def test_help_imports_nothing_heavy():
    code = ("import sys\nfrom roboadapt.runtime.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "heavy = sorted(m for m in ('numpy', 'casadi', 'pydantic', 'yaml', 'scipy', 'sympy', 'matplotlib')"
            " if m in sys.modules)\nprint('HEAVY', heavy, file=sys.stderr)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "HEAVY []" in proc.stderr, proc.stderr
    assert "exit codes" in proc.stdout and "examples" in proc.stdout


# --------------------------------------------------------------------------- exit codes


def test_bad_description_exits_2_with_path_and_reason(capsys):
    assert main(["check", str(BAD)]) == 2
    err = capsys.readouterr().err
    assert re.search(r"^error: links?\[\d\]\.\w+.*: ", err, re.M) or re.search(r"^error: \S+: ", err, re.M), err
    assert "Traceback" not in err


def test_bad_scenario_exits_2(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(f"robot: {ROOT / 'robots' / 'fourbar_arm.yaml'}\nlaw: slotine-li\n"
                                     "adaptation: gradient\nduration: -1\n")
    assert main(["--quiet", "simulate", str(tmp_path / "s.yaml")]) == 2
    err = capsys.readouterr().err
    assert "duration" in err and "Traceback" not in err


def _results(monkeypatch, change):
    import roboadapt.symbolic.checks as checks
    real = checks.check_model

    def patched(model, *a, **k):
        out = real(model, *a, **k)
        change(out)
        return out
    monkeypatch.setattr(checks, "check_model", patched)


def test_check_exit_codes_hold_fail_undecided(monkeypatch, capsys):
    assert main(["--quiet", "check", str(ONE)]) == 0
    _results(monkeypatch, lambda out: setattr(out[0], "holds", None))
    assert main(["--quiet", "check", str(ONE)]) == 3
    assert "NOT DECIDED" in capsys.readouterr().out
    assert main(["--quiet", "check", "--json", str(ONE)]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["all_hold"] is False and doc["undecided"] == ["H_symmetric"]

    def fail_one(out):
        out[0].holds = None
        out[1].holds = False
    _results(monkeypatch, fail_one)
    assert main(["--quiet", "check", str(ONE)]) == 1       # a decided failure outranks an undecided check


@pytest.mark.parametrize("exc, words", [(MemoryError(), "out of memory"),
                                        (RecursionError("maximum recursion depth exceeded"), "recursion"),
                                        (KeyError("surprise"), "internal error: KeyError"),
                                        (OSError(errno.ENOSPC, "No space left on device"), "exhausted resource")])
def test_crashes_exit_3_with_one_line_and_traceback_only_with_debug(monkeypatch, capsys, exc, words):
    import roboadapt.symbolic.model as model

    def boom(robot):
        raise exc
    monkeypatch.setattr(model, "build_model", boom)
    assert main(["--quiet", "check", str(ONE)]) == 3
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert main(["--quiet", "check", "--debug", str(ONE)]) == 3
    assert "Traceback" in capsys.readouterr().err


def test_crash_in_a_subprocess_exits_3_not_1(tmp_path):
    """Reproduction: an uncaught exception ended with exit 1, the code of a failing check."""
    code = ("import sys\nimport roboadapt.symbolic.model as m\n"
            "def boom(r):\n    raise MemoryError()\nm.build_model = boom\n"
            "from roboadapt.runtime.cli import main\nsys.exit(main(['--quiet', 'check', sys.argv[1]]))\n")
    proc = subprocess.run([sys.executable, "-c", code, str(ONE)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3 and "Traceback" not in proc.stderr, proc.stderr


# --------------------------------------------------------------------------- I/O


FOURBAR_SCN = ROOT / "robots" / "scenarios" / "fourbar_slotine_li.yaml"


def test_json_into_a_missing_directory_is_refused_before_running(tmp_path, capsys, monkeypatch):
    import roboadapt.runtime.simulate as simulate
    monkeypatch.setattr(simulate, "run", lambda *a, **k: pytest.fail("ran despite an unusable --json"))
    assert main(["--quiet", "simulate", str(FOURBAR_SCN), "--json", str(tmp_path / "no" / "m.json")]) == 2
    err = capsys.readouterr().err
    assert "--json" in err and "no such directory" in err and "Traceback" not in err
    assert main(["--quiet", "simulate", str(FOURBAR_SCN), "--log", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_json_onto_a_full_disk_is_a_message(tmp_path, capsys):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    assert main(["--quiet", "simulate", str(FOURBAR_SCN), "--json", "/dev/full"]) == 3
    err = capsys.readouterr().err
    assert "No space left on device" in err and "/dev/full" in err and "Traceback" not in err


def test_check_json_to_a_full_stdout_is_a_message():
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        proc = _run("--quiet", "check", "--json", str(ONE), stdout=full)
    assert proc.returncode == 3 and "No space left" in proc.stderr and "Traceback" not in proc.stderr


def test_interrupted_write_leaves_no_partial_file_and_keeps_the_old_one(tmp_path):
    target = tmp_path / "metrics.json"
    target.write_text('{"old": true}\n')

    def disk_full_midway(p):
        with open(p, "w") as f:
            f.write('{"new": ')
        raise OSError(errno.ENOSPC, "No space left on device")
    with pytest.raises(cli.ResourceError, match="No space left"):
        cli.write_atomic(target, disk_full_midway, "--json")
    assert os.listdir(tmp_path) == ["metrics.json"] and target.read_text() == '{"old": true}\n'
    with pytest.raises(cli.UsageError):
        cli.write_atomic(tmp_path / "missing" / "x.json", lambda p: p.write_text("x"), "--json")


def test_simulate_writes_complete_outputs(tmp_path):
    proc = _run("--quiet", "simulate", str(FOURBAR_SCN), "--json", str(tmp_path / "m.json"),
                "--log", str(tmp_path / "run"))
    assert proc.returncode == 0, proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["m.json", "run.npz"]
    m = json.loads((tmp_path / "m.json").read_text())
    import numpy as np
    log = np.load(tmp_path / "run.npz")
    assert log["q"].shape[1] == len(m["joints"]) == 2


# --------------------------------------------------------------------------- pickling, reproduce


def test_errors_that_cross_the_process_pool_pickle():
    from roboadapt.codegen.generate import OutputError, ProvenanceError
    from roboadapt.codegen.laws import LawError
    from roboadapt.runtime.build import BuildError
    from roboadapt.symbolic.description import DescriptionError
    from roboadapt.symbolic.expressions import ExpressionError

    err = DescriptionError([("links[1].inertia", "not positive definite"), ("", "and another")])
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is DescriptionError and back.problems == err.problems and str(back) == str(err)
    for e in (LawError("x"), BuildError("y"), ExpressionError("z"), OutputError("o"), ProvenanceError("p")):
        b = pickle.loads(pickle.dumps(e))
        assert type(b) is type(e) and str(b) == str(e)


def test_bad_study_file_in_reproduce_reports_path_and_reason(tmp_path, monkeypatch, capsys):
    """Reproduction: the DescriptionError raised in a worker did not unpickle, and the pool
    reported BrokenProcessPool instead of the file's problem."""
    import roboadapt.runtime.reproduce as rep
    import roboadapt.runtime.study_runs as study_runs
    from roboadapt.runtime.verdicts import Study

    scen = tmp_path / "thesis"
    scen.mkdir()
    for name in ("bad_a", "bad_b"):
        (scen / f"{name}.yaml").write_text("robot: ../nowhere.yaml\nlaw: slotine-li\n")
    monkeypatch.setattr(study_runs, "SCEN", scen)   # the pool forks: workers see the patched module
    monkeypatch.setattr(rep, "STUDIES", [Study("9.9", "bad study", ["bad_a", "bad_b"], {})])
    code = main(["--quiet", "reproduce", "--only", "9.9", "--workers", "2", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "BrokenProcessPool" not in err and "Traceback" not in err
    assert re.search(r"error: robot \(\.\./nowhere\.yaml\).*: .*nowhere", err), err


# --------------------------------------------------------------------------- progress


def test_check_prints_one_progress_line_per_stage_on_a_non_tty_stderr(tmp_path):
    proc = _run("check", str(ONE))
    assert proc.returncode == 0
    lines = proc.stderr.splitlines()
    names = [ln.split()[1] for ln in proc.stdout.splitlines() if ln.strip().startswith("holds")]
    assert any("deriving" in ln for ln in lines)
    assert len(names) >= 10
    for n in names:
        assert sum(f"check {n}:" in ln for ln in lines) == 1, (n, lines)
    quiet = _run("--quiet", "check", str(ONE))
    untimed = lambda text: re.sub(r"\d+\.\d+ s", "", text)  # noqa: E731 — the derivation time varies
    assert quiet.returncode == 0 and quiet.stderr == "" and untimed(quiet.stdout) == untimed(proc.stdout)
    assert _run("check", "--quiet", str(ONE)).stderr == ""


def test_generate_prints_its_stages(tmp_path):
    proc = _run("generate", str(ONE), "--out", str(tmp_path / "g"))
    assert proc.returncode == 0, proc.stderr
    for stage in ("deriving", "kernels", "plant", "controller one_link_slotine_li", "manifest"):
        assert stage in proc.stderr
    assert _run("generate", "--quiet", str(ONE), "--out", str(tmp_path / "g")).stderr == ""


# --------------------------------------------------------------------------- bundled:, examples


def test_bundled_names_work_from_any_directory(tmp_path):
    proc = _run("--quiet", "check", "bundled:one_link", cwd=tmp_path)
    assert proc.returncode == 0 and "one_link" in proc.stdout, proc.stderr
    proc = _run("--quiet", "simulate", "bundled:scenarios/fourbar_slotine_li", "--json", "m.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "m.json").read_text())["robot"] == "fourbar_arm"
    proc = _run("--quiet", "generate", "bundled:one_link.yaml", "--out", "g", cwd=tmp_path)
    assert proc.returncode == 0 and (tmp_path / "g" / "MANIFEST.txt").is_file()


def test_unknown_bundled_name_lists_the_choices(tmp_path, capsys):
    assert main(["--quiet", "check", "bundled:no_such_robot"]) == 2
    err = capsys.readouterr().err
    assert "bundled:no_such_robot" in err and "fourbar_arm" in err
    assert main(["--quiet", "check", "bundled:../pyproject.toml"]) == 2


def test_examples_copy(tmp_path, capsys):
    dest = tmp_path / "ex"
    assert main(["--quiet", "examples", "--copy", str(dest)]) == 0
    bundled = sorted(p.relative_to(ROOT / "robots").as_posix() for p in (ROOT / "robots").rglob("*")
                     if p.is_file() and p.name != "__init__.py" and "__pycache__" not in p.parts)
    assert "urdf/panda/LICENSE" in bundled          # the shipped URDFs travel with their licences
    copied = sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*") if p.is_file())
    assert copied == bundled
    proc = _run("--quiet", "check", "ex/one_link.yaml", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # a non-empty folder is refused and left as it was
    other = tmp_path / "other"
    other.mkdir()
    (other / "mine.txt").write_text("mine\n")
    assert main(["--quiet", "examples", "--copy", str(other)]) == 2
    assert "not empty" in capsys.readouterr().err and os.listdir(other) == ["mine.txt"]
    (tmp_path / "afile").write_text("x")
    assert main(["--quiet", "examples", "--copy", str(tmp_path / "afile")]) == 2
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["--quiet", "examples", "--copy", str(empty)]) == 0 and (empty / "fourbar_arm.yaml").is_file()
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".")]


def test_untrusted_build_cache_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    """A group-writable cache folder is refused by the build (runtime/build.py): exit 3, one line."""
    cache = tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o777)
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    code = main(["--quiet", "simulate", "bundled:scenarios/fourbar_slotine_li"])
    err = capsys.readouterr().err
    assert code == 3, err
    assert err.startswith("error: build cache:") and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_description_warnings_are_printed(tmp_path, capsys):
    """A non-unit axis is accepted with a warning (docs/descriptions.md); the CLI shows it."""
    p = tmp_path / "tilt.yaml"
    p.write_text("name: tilt\nplanar: false\ncoordinates:\n  - {name: q1, type: revolute, limits: [-pi, pi]}\n"
                 "bodies:\n  - {name: l1, parent: base, joint: {type: revolute, axis: [0, 1, 1], position: q1},"
                 " mass: 1, com: [0.1, 0, 0], inertia: {ixx: 0.01, iyy: 0.01, izz: 0.01}}\n")
    assert main(["--quiet", "check", str(p)]) == 0
    err = capsys.readouterr().err
    assert "warning: bodies[0].joint.axis: not a unit vector" in err
