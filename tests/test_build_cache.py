"""The build cache: per-user, private, verified before loading (a planted library is never run)."""
import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from roboadapt.runtime import build

SRC = """
#include "tiny.h"
int tiny_answer(void) { return 42; }
"""
HDR = "#ifndef TINY_H\n#define TINY_H\nint tiny_answer(void);\n#endif\n"


def _sources(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    (src / "tiny.c").write_text(SRC)
    (src / "tiny.h").write_text(HDR)
    return src


def _plant(path: Path, marker: Path, tmp_path: Path):
    """Compile a library that writes ``marker`` from its constructor and answers 666."""
    evil = tmp_path / "evil.c"
    evil.write_text(textwrap.dedent(f"""
        #include <stdio.h>
        __attribute__((constructor)) static void planted(void) {{
            FILE *f = fopen("{marker}", "w"); if (f) {{ fputs("ran", f); fclose(f); }}
        }}
        int tiny_answer(void) {{ return 666; }}
    """))
    path.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([build.compiler(), "-shared", "-fPIC", "-o", str(path), str(evil)], check=True)


def _answer_in_subprocess(src, cache, marker_env=None):
    """Build and load in a fresh process (a planted library loaded here would stay loaded)."""
    code = textwrap.dedent(f"""
        import ctypes
        from roboadapt.runtime import build
        lib = build.load(build.build_shared({str(src)!r}, "tiny"))
        print(lib.tiny_answer())
    """)
    env = {**os.environ, "ROBOADAPT_CACHE": str(cache)}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    return int(r.stdout.strip())


@pytest.mark.parametrize("record", ["none", "forged_hash", "other_key"])
def test_planted_library_under_the_predicted_key_is_not_loaded(tmp_path, monkeypatch, record):
    cache = tmp_path / "cache"
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    src = _sources(tmp_path)
    lib, rec, key = build.entry_paths(src, "tiny")      # the key an attacker can predict
    marker = tmp_path / "PLANTED_CODE_RAN"
    _plant(lib, marker, tmp_path)
    os.chmod(lib.parent, 0o700)
    if record == "forged_hash":                          # a record that does not match the bytes
        rec.write_text(json.dumps({"key": key, "file": lib.name, "sha256": "0" * 64}))
    elif record == "other_key":                          # the planted file's own hash, but another key
        import hashlib
        rec.write_text(json.dumps({"key": "f" * 64, "file": lib.name,
                                   "sha256": hashlib.sha256(lib.read_bytes()).hexdigest()}))
    assert _answer_in_subprocess(src, cache) == 42       # the real library was built and loaded
    assert not marker.exists()                           # the planted constructor never ran
    doc = json.loads(rec.read_text())
    assert doc["key"] == key and doc["sha256"] == __import__("hashlib").sha256(lib.read_bytes()).hexdigest()


def test_load_refuses_a_cached_library_changed_after_the_build(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    src = _sources(tmp_path)
    lib = build.build_shared(src, "tiny")
    marker = tmp_path / "PLANTED_CODE_RAN"
    _plant(lib, marker, tmp_path)                        # swapped in after the record was written
    with pytest.raises(build.BuildError, match="recorded SHA-256"):
        build.load(lib)
    assert not marker.exists()
    again = build.build_shared(src, "tiny")              # the next build repairs the entry
    assert again == lib and _answer_in_subprocess(src, cache) == 42 and not marker.exists()


def test_cache_is_created_private_and_reused(tmp_path, monkeypatch):
    cache = tmp_path / "deep" / "cache"
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    src = _sources(tmp_path)
    lib = build.build_shared(src, "tiny")
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    assert lib.parent.parent == cache
    mtime = lib.stat().st_mtime_ns
    assert build.build_shared(src, "tiny") == lib and lib.stat().st_mtime_ns == mtime   # not rebuilt
    assert build.load(lib).tiny_answer() == 42
    assert not [p for p in cache.iterdir() if p.name.startswith(".build-")]             # no temporaries left


@pytest.mark.parametrize("mode", [0o770, 0o707, 0o777])
def test_group_or_world_writable_cache_is_refused(tmp_path, monkeypatch, mode):
    cache = tmp_path / "cache"
    cache.mkdir()
    os.chmod(cache, mode)
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    with pytest.raises(build.CacheError, match="writable by group or others"):
        build.build_shared(_sources(tmp_path), "tiny")
    assert list(cache.iterdir()) == []


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to chown")
def test_cache_really_owned_by_someone_else_is_refused(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    os.chown(cache, 54321, -1)
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    with pytest.raises(build.CacheError, match="owned by another user"):
        build.build_shared(_sources(tmp_path), "tiny")


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to chown")
def test_entry_owned_by_someone_else_is_rebuilt(tmp_path, monkeypatch):
    """A library (with a matching record) owned by another user is not trusted."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    src = _sources(tmp_path)
    lib = build.build_shared(src, "tiny")
    os.chown(lib, 54321, -1)
    with pytest.raises(build.BuildError, match="recorded SHA-256"):
        build.load(lib)
    assert build.build_shared(src, "tiny") == lib and lib.stat().st_uid == os.geteuid()


def test_cache_owned_by_someone_else_is_refused(tmp_path, monkeypatch):
    """(for unprivileged runs: os.stat reports another owner)"""
    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    real_stat = os.stat

    class Foreign:
        def __init__(self, st):
            self._st = st

        def __getattr__(self, k):
            return self._st.st_uid + 1 if k == "st_uid" else getattr(self._st, k)

    def fake_stat(p, *a, **k):
        st = real_stat(p, *a, **k)
        return Foreign(st) if Path(p) == cache else st
    monkeypatch.setattr(build.os, "stat", fake_stat)     # (tests cannot chown as an ordinary user)
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    with pytest.raises(build.CacheError, match="owned by another user"):
        build.cache_dir()


def test_cache_location_follows_xdg_then_home(tmp_path, monkeypatch):
    monkeypatch.delenv("ROBOADAPT_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert build.cache_dir() == tmp_path / "xdg" / "roboadapt"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert build.cache_dir() == tmp_path / "home" / ".cache" / "roboadapt"
    assert "tmp" not in str(build.cache_dir().relative_to(tmp_path))


def test_a_file_as_cache_is_refused(tmp_path, monkeypatch):
    f = tmp_path / "notadir"
    f.write_text("x")
    monkeypatch.setenv("ROBOADAPT_CACHE", str(f))
    with pytest.raises(build.CacheError, match="not a directory"):
        build.cache_dir()


def test_sanitize_environment_builds_instrumented_libraries(tmp_path, monkeypatch):
    """ROBOADAPT_SANITIZE=1 (what .ci/run's second step sets) compiles with ASan/UBSan: another
    cache key, and the library calls the sanitizer runtime (checked with nm, not loaded: it
    needs the runtime preloaded)."""
    import shutil
    if not shutil.which("nm"):
        pytest.skip("no nm")
    src = _sources(tmp_path)
    monkeypatch.setenv("ROBOADAPT_CACHE", str(tmp_path / "cache"))
    plain = build.build_shared(src, "answer")
    monkeypatch.setenv("ROBOADAPT_SANITIZE", "1")
    sanitized = build.build_shared(src, "answer")
    assert sanitized != plain
    syms = subprocess.run(["nm", "-D", str(sanitized)], capture_output=True, text=True).stdout
    assert "__asan_" in syms or "__ubsan_" in syms
    assert "__asan_" not in subprocess.run(["nm", "-D", str(plain)], capture_output=True, text=True).stdout
