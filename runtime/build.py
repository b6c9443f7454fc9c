"""Compile generated C with the system compiler and load it (ctypes).

Sources are compiled with the same strict flags the generated Makefile uses
(``-std=c99 -Wall -Wextra -Werror -pedantic``), optionally with sanitizers,
into a cache directory keyed by the hash of the sources and flags, so the same
sources are compiled once.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from roboadapt.codegen.generate import CFLAGS

CACHE = Path(os.environ.get("ROBOADAPT_CACHE", Path(tempfile.gettempdir()) / "roboadapt-build"))


class BuildError(RuntimeError):
    pass


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise BuildError("no C compiler found (set CC)")
    return cc


def build_shared(src_dir: Path, name: str, extra_flags: tuple[str, ...] = ()) -> Path:
    """Compile every ``*.c`` in src_dir into one shared library; return its path."""
    src_dir = Path(src_dir)
    sources = sorted(src_dir.glob("*.c"))
    if not sources:
        raise BuildError(f"no C sources in {src_dir}")
    flags = CFLAGS.split() + list(extra_flags)
    h = hashlib.sha256(" ".join(flags).encode())
    for f in sorted(src_dir.glob("*.[ch]")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    out_dir = CACHE / h.hexdigest()[:20]
    lib = out_dir / f"lib{name}.so"
    if lib.exists():
        return lib
    tmp = Path(tempfile.mkdtemp(prefix="build-", dir=CACHE if CACHE.exists() else None))
    try:
        cmd = [compiler(), *flags, "-shared", "-o", str(tmp / lib.name), *map(str, sources), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=src_dir)
        if proc.returncode != 0:
            raise BuildError(f"compilation failed:\n{' '.join(cmd)}\n{proc.stderr}")
        out_dir.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / lib.name, lib)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return lib


def load(lib: Path) -> ctypes.CDLL:
    return ctypes.CDLL(str(lib))
