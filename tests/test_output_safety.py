"""`generate --out`: never delete what roboadapt did not write; atomic replacement; provenance.

Every test drives the command (``roboadapt.runtime.cli.main`` in-process, or the installed
entry point in a subprocess for ``--out .`` and the signals) and judges by the file system:
what is still there, byte for byte, afterwards.  The hashes the manifest must record are
recomputed here with :mod:`hashlib` from the files themselves.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from roboadapt.runtime.cli import main

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "robots" / "one_link.yaml"           # the smallest robot: generation takes ~0.1 s
SMALL_URDF = ROOT / "tests" / "data" / "urdf" / "small_arm.urdf"


def tree(folder: Path) -> dict[str, bytes | str]:
    """Everything below ``folder``: relative path -> bytes (files), 'dir', or 'link:<target>'."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = p.relative_to(folder).as_posix()
            out[rel] = (f"link:{os.readlink(p)}" if p.is_symlink() else "dir" if p.is_dir() else p.read_bytes())
    return out


def generate(out, *extra) -> int:
    return main(["--quiet", "generate", str(ROBOT), "--out", str(out), *extra])


@pytest.fixture()
def work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _user_folder(folder: Path, manifest_text="my own notes\n"):
    folder.mkdir()
    (folder / "MANIFEST.txt").write_text(manifest_text)
    (folder / "thesis.tex").write_text("\\chapter{mine}\n")
    (folder / "data").mkdir()
    (folder / "data" / "run1.csv").write_text("1,2,3\n")


def test_folder_with_a_foreign_manifest_is_not_emptied(work, capsys):
    """Reproduction: any file named MANIFEST.txt used to be taken as proof."""
    _user_folder(work / "mine")
    before = tree(work / "mine")
    assert generate(work / "mine") == 2
    assert tree(work / "mine") == before
    err = capsys.readouterr().err
    assert "mine" in err and "MANIFEST.txt" in err and "refusing" in err
    assert sorted(os.listdir(work)) == ["mine"]  # no temporary folder either


def test_manifest_copied_from_a_generated_folder_does_not_prove_other_content(work, capsys):
    """The proof is the content: a real manifest next to files with the listed names but
    other bytes (or next to extra files) does not allow replacing them."""
    assert generate(work / "g") == 0
    (work / "mine").mkdir()
    shutil.copy(work / "g" / "MANIFEST.txt", work / "mine" / "MANIFEST.txt")
    (work / "mine" / "Makefile").write_text("all:\n\techo my own Makefile\n")
    before = tree(work / "mine")
    assert generate(work / "mine") == 2
    assert tree(work / "mine") == before
    assert "Makefile" in capsys.readouterr().err


def test_extra_files_in_a_generated_folder_are_named_and_kept(work, capsys):
    assert generate(work / "g") == 0
    (work / "g" / "notes.txt").write_text("tuning log\n")
    (work / "g" / "plots").mkdir()
    (work / "g" / "plots" / "a.png").write_bytes(b"\x89PNG")
    before = tree(work / "g")
    assert generate(work / "g") == 2
    assert tree(work / "g") == before
    err = capsys.readouterr().err
    assert "notes.txt" in err and "plots/" in err


def test_edited_generated_file_is_not_overwritten(work, capsys):
    assert generate(work / "g") == 0
    c = work / "g" / "one_link_plant.c"
    c.write_text(c.read_text() + "/* my fix */\n")
    before = tree(work / "g")
    assert generate(work / "g") == 2
    assert tree(work / "g") == before
    assert "one_link_plant.c" in capsys.readouterr().err


def test_own_output_is_replaced_including_the_makefile_build_products(work):
    assert generate(work / "g") == 0
    first = tree(work / "g")
    for name in ("one_link_plant.o", "libone_link.a", "libone_link.so"):   # what `make` leaves
        (work / "g" / name).write_bytes(b"\x7fELF")
    assert generate(work / "g", "--adaptation", "gradient") == 0
    second = tree(work / "g")
    assert "one_link_slotine_li_gradient.c" in second and "one_link_slotine_li.c" not in second
    assert "libone_link.so" not in second                                   # stale products gone
    assert second["Makefile"] == first["Makefile"]
    assert sorted(os.listdir(work)) == ["g"]


def test_manifest_lists_every_file_with_its_sha256_and_the_description_hash(work):
    assert generate(work / "g") == 0
    lines = (work / "g" / "MANIFEST.txt").read_text().splitlines()
    assert lines[0] == "roboadapt generated sources, manifest format 2"
    listed = {ln.split()[2]: ln.split()[1] for ln in lines if ln.startswith("file ")}
    on_disk = {p.relative_to(work / "g").as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
               for p in (work / "g").rglob("*") if p.is_file() and p.name != "MANIFEST.txt"}
    assert "example/example_main.c" in on_disk          # the deployment kit's subfolder is listed too
    assert listed == on_disk
    desc = [ln.split() for ln in lines if ln.startswith("description ")]
    assert desc == [["description", hashlib.sha256(ROBOT.read_bytes()).hexdigest(), "one_link.yaml"]]
    gen = [ln for ln in lines if ln.startswith("generator ")]
    assert len(gen) == 1 and len(gen[0].split()[1]) == 64


def test_manifest_records_the_imported_urdf(work):
    shutil.copy(SMALL_URDF, work / "small_arm.urdf")
    (work / "small.yaml").write_text("name: small_arm\nurdf: {file: small_arm.urdf}\n")
    assert main(["--quiet", "generate", str(work / "small.yaml"), "--out", str(work / "g")]) == 0
    lines = (work / "g" / "MANIFEST.txt").read_text().splitlines()
    urdf = [ln.split() for ln in lines if ln.startswith("urdf ")]
    assert urdf == [["urdf", hashlib.sha256(SMALL_URDF.read_bytes()).hexdigest(), "small_arm.urdf"]]


def test_legacy_manifest_folder_is_replaced_but_not_with_user_files(work, capsys):
    """Folders written before the hashed manifest (format 1: name lines only) can still be
    regenerated (generated/ in the repository is one) — but not if they hold anything else."""
    assert generate(work / "g") == 0
    # what a format-1 generator wrote: sources and the Makefile, none of the deployment kit
    for extra in ("CMakeLists.txt", "one_link_controller.pc", "one_link_parameters.h"):
        (work / "g" / extra).unlink()
    shutil.rmtree(work / "g" / "example")
    (work / "g" / "MANIFEST.txt").write_text(
        "roboadapt generated sources for robot one_link\ncasadi 3.8.2\n"
        "controller one_link_slotine_li: law slotine-li, adaptation none\n")
    shutil.copytree(work / "g", work / "h")
    (work / "h" / "one_link_notes.c").write_text("int mine;\n")
    before = tree(work / "h")
    assert generate(work / "g") == 0
    assert (work / "g" / "MANIFEST.txt").read_text().startswith("roboadapt generated sources, manifest format 2")
    assert generate(work / "h") == 2
    assert tree(work / "h") == before
    assert "one_link_notes.c" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["file", "symlink", "dangling symlink"])
def test_file_or_symlink_as_out_gets_a_message(work, kind, capsys):
    (work / "real").mkdir()
    (work / "real" / "keep.txt").write_text("keep\n")
    if kind == "file":
        (work / "out").write_text("a file\n")
    elif kind == "symlink":
        assert generate(work / "gen") == 0           # even a link to a folder roboadapt wrote
        os.symlink("gen", work / "out")
    else:
        os.symlink("nowhere", work / "out")
    before = tree(work)
    assert generate(work / "out") == 2
    assert tree(work) == before
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "out" in err and "Traceback" not in err
    assert ("not a folder" in err) if kind == "file" else ("symlink" in err)


def test_relative_out_and_dotdot(work):
    (work / "a").mkdir()
    assert main(["--quiet", "generate", str(ROBOT), "--out", "a/../b/g"]) == 0
    assert (work / "b" / "g" / "MANIFEST.txt").is_file()
    assert main(["--quiet", "generate", str(ROBOT), "--out", "b/g"]) == 0
    assert sorted(os.listdir(work / "b")) == ["g"]


def _cli(*args, cwd, **kw):
    return subprocess.run([sys.executable, "-m", "roboadapt", "--quiet", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300, **kw)


def test_out_dot_inside_a_generated_folder(work):
    """Reproduction: `--out .` used to end in OSError and an emptied folder."""
    assert generate(work / "g") == 0
    proc = _cli("generate", str(ROBOT), "--adaptation", "gradient", "--out", ".", cwd=work / "g")
    assert proc.returncode == 0, proc.stderr
    assert "one_link_slotine_li_gradient.c" in os.listdir(work / "g")
    assert sorted(os.listdir(work)) == ["g"]


def test_out_dot_in_a_user_folder_is_refused(work):
    _user_folder(work / "mine")
    before = tree(work / "mine")
    proc = _cli("generate", str(ROBOT), "--out", ".", cwd=work / "mine")
    assert proc.returncode == 2 and "refusing" in proc.stderr and "Traceback" not in proc.stderr
    assert tree(work / "mine") == before


def test_out_dot_in_an_empty_folder(work):
    (work / "e").mkdir()
    proc = _cli("generate", str(ROBOT), "--out", ".", cwd=work / "e")
    assert proc.returncode == 0, proc.stderr
    assert (work / "e" / "MANIFEST.txt").is_file() and sorted(os.listdir(work)) == ["e"]


# --------------------------------------------------------------------------- signals

_SLOW = textwrap.dedent("""
    import sys, time
    import roboadapt.codegen.generate as g
    from roboadapt.runtime.cli import main
    real = g.generate_kernels
    def slow(model, folder):
        out = real(model, folder)
        print("generating", flush=True)
        # short sleeps: a signal may be delivered to another thread (BLAS), and CPython then
        # runs the handler when the main thread next executes bytecode, as generation does
        for _ in range(2400):
            time.sleep(0.05)
        return out
    g.generate_kernels = slow
    sys.exit(main(["--quiet", "generate", sys.argv[1], "--out", sys.argv[2]]))
""")


def _start_slow(work, out):
    proc = subprocess.Popen([sys.executable, "-c", _SLOW, str(ROBOT), str(out)], cwd=work,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline().strip()
    if line != "generating":
        proc.kill()
        pytest.fail(f"the slowed generate did not start: {line!r} {proc.communicate()[1]}")
    return proc


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 128 + signal.SIGTERM), (signal.SIGINT, 130)])
def test_signal_during_generation_leaves_nothing_and_keeps_the_old_folder(work, sig, code):
    """Reproduction: SIGTERM used to leave a hidden temporary folder behind."""
    assert generate(work / "g") == 0
    before = tree(work)
    proc = _start_slow(work, work / "g")
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, err
    assert "Traceback" not in err
    assert tree(work) == before


def test_stale_temporary_folder_after_sigkill_is_cleaned_next_time(work):
    proc = _start_slow(work, work / "g")
    proc.kill()
    proc.wait(timeout=60)
    stale = [n for n in os.listdir(work) if n.startswith(".")]
    assert len(stale) == 1 and not (work / "g").exists()
    # look-alikes that are not ours, or whose process still runs, are left alone
    (work / ".roboadapt-tmp-1-mine").mkdir()                      # no marker inside
    (work / ".roboadapt-tmp-1-mine" / "data.txt").write_text("x")
    live = work / f".roboadapt-tmp-{os.getpid()}-live"            # marker, but its process is alive
    shutil.copytree(work / stale[0], live)
    assert generate(work / "g") == 0
    assert sorted(os.listdir(work)) == sorted([".roboadapt-tmp-1-mine", live.name, "g"])
    assert (work / ".roboadapt-tmp-1-mine" / "data.txt").read_text() == "x"


def test_failure_during_generation_keeps_the_old_folder(work, monkeypatch):
    import roboadapt.codegen.generate as g
    assert generate(work / "g") == 0
    before = tree(work)

    def broken(*a, **k):
        raise RuntimeError("boom")
    monkeypatch.setattr(g, "plant_sources", broken)
    assert generate(work / "g") == 3
    assert tree(work) == before


# --------------------------------------------------------------------------- simulate --generated

SCEN = ROOT / "robots" / "scenarios" / "fourbar_slotine_li.yaml"


@pytest.fixture(scope="module")
def fourbar(tmp_path_factory):
    """The four-bar's robots/ and scenario copied, and its scenario's law generated."""
    d = tmp_path_factory.mktemp("fourbar")
    shutil.copy(ROOT / "robots" / "fourbar_arm.yaml", d / "fourbar_arm.yaml")
    (d / "scenarios").mkdir()
    shutil.copy(SCEN, d / "scenarios" / SCEN.name)
    assert main(["--quiet", "generate", str(d / "fourbar_arm.yaml"), "--adaptation", "gradient",
                 "--out", str(d / "gen")]) == 0
    return d


def test_simulate_generated_accepts_its_own_folder(fourbar, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(fourbar, out)
    assert main(["--quiet", "simulate", str(out / "scenarios" / SCEN.name), "--generated", str(out / "gen")]) == 0


def test_simulate_generated_refuses_another_description(fourbar, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(fourbar, out)
    desc = out / "fourbar_arm.yaml"
    desc.write_text(desc.read_text().replace("title:", "# edited\ntitle:", 1))
    assert main(["--quiet", "simulate", str(out / "scenarios" / SCEN.name), "--generated", str(out / "gen")]) == 2
    err = capsys.readouterr().err
    assert "different description" in err and "fourbar_arm.yaml" in err and "--adaptation gradient" in err


def test_simulate_generated_refuses_another_generator(fourbar, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(fourbar, out)
    man = out / "gen" / "MANIFEST.txt"
    lines = man.read_text().splitlines()
    lines = [("generator " + "0" * 64 + " (older)") if ln.startswith("generator ") else ln for ln in lines]
    man.write_text("\n".join(lines) + "\n")
    assert main(["--quiet", "simulate", str(out / "scenarios" / SCEN.name), "--generated", str(out / "gen")]) == 2
    assert "different roboadapt generator" in capsys.readouterr().err


def test_simulate_generated_refuses_a_folder_without_manifest(fourbar, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(fourbar, out)
    (out / "gen" / "MANIFEST.txt").unlink()
    assert main(["--quiet", "simulate", str(out / "scenarios" / SCEN.name), "--generated", str(out / "gen")]) == 2
    assert "MANIFEST.txt" in capsys.readouterr().err


def test_generator_hash_follows_the_sources(tmp_path, monkeypatch):
    """The generator hash covers the files of symbolic/ and codegen/ (a copy with one byte
    changed hashes differently) and the CasADi version."""
    import casadi as ca

    import roboadapt.codegen.generate as g
    import roboadapt.symbolic as symbolic
    h0 = g.generator_hash()
    monkeypatch.setattr(ca, "__version__", ca.__version__ + "x")
    assert g.generator_hash() != h0
    monkeypatch.undo()
    fake = tmp_path / "symbolic"
    shutil.copytree(Path(symbolic.__file__).parent, fake, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(symbolic, "__file__", str(fake / "__init__.py"))
    assert g.generator_hash() == h0
    (fake / "model.py").write_text((fake / "model.py").read_text() + "\n")
    assert g.generator_hash() != h0


def test_file_added_between_the_check_and_the_swap_is_kept(work, monkeypatch, capsys):
    """The folder is verified again after it is renamed aside: a file created after the last
    check (another process writing there) is not deleted; the old folder is put back."""
    import roboadapt.codegen.generate as g
    assert generate(work / "g") == 0
    real, calls = g.check_out_dir, []

    def late_writer(out_dir):
        res = real(out_dir)
        calls.append(out_dir)
        if len(calls) == 3:   # the CLI's check, write_sources' first, and its last before the swap
            (work / "g" / "late.txt").write_text("written meanwhile\n")
        return res
    monkeypatch.setattr(g, "check_out_dir", late_writer)
    before_names = sorted(os.listdir(work / "g"))
    assert main(["--quiet", "generate", str(ROBOT), "--out", str(work / "g")]) == 2
    assert (work / "g" / "late.txt").read_text() == "written meanwhile\n"
    assert sorted(os.listdir(work / "g")) == sorted(before_names + ["late.txt"])
    assert sorted(os.listdir(work)) == ["g"] and "late.txt" in capsys.readouterr().err


def test_out_dot_says_how_to_see_the_new_files(work):
    assert generate(work / "g") == 0
    proc = _cli("generate", str(ROBOT), "--out", ".", cwd=work / "g")
    assert proc.returncode == 0 and "cd ." in proc.stderr


def test_a_file_planted_in_the_example_subfolder_is_not_deleted(work):
    """The deployment kit writes example/; a user's file put there makes the folder not ours."""
    assert generate(work / "g") == 0
    (work / "g" / "example" / "notes.txt").write_text("mine")
    assert generate(work / "g") == 2
    assert (work / "g" / "example" / "notes.txt").read_text() == "mine"
    (work / "g" / "example" / "notes.txt").unlink()
    subprocess.run(["make", "-s", "-C", str(work / "g"), "example"], check=True, capture_output=True)
    assert generate(work / "g") == 0                  # the Makefile's example binary is a build product
