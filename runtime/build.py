"""Compile generated C with the system compiler and load it (ctypes), through a build cache you can trust.

Sources are compiled with the same strict flags the generated Makefile uses
(``-std=c99 -Wall -Wextra -Werror -pedantic``), optionally with sanitizers, into a
per-user cache keyed by the SHA-256 of the compiler, the flags and every ``*.c``/``*.h``
(names and contents), so the same sources are compiled once.

The cache (see ``docs/scenarios.md``, "Build cache"):

* lives in ``$ROBOADAPT_CACHE`` if set, else ``$XDG_CACHE_HOME/roboadapt``, else
  ``~/.cache/roboadapt`` — never in a shared temporary directory;
* is created with mode 0700; an existing folder is refused (:class:`CacheError`, a
  one-line message) if it is not a directory, is owned by another user, or is writable by
  group or others;
* holds one folder per key with ``lib<robot>.so`` and ``lib<robot>.so.sha256``, the record
  of the key and of the library's SHA-256.  Both are written to temporary names and renamed
  into place (library first, record last), so a reader never sees a half-written entry;
* is verified at load time: :func:`load` opens the cached file once, hashes what it opened,
  compares with the record, and loads the path only if it still names that very file
  (same device, inode, size and mtime).  A library whose
  record is missing, unreadable, for another key or for other bytes is never loaded: it is
  rebuilt (the stale entry replaced).
"""
from __future__ import annotations

import contextlib
import ctypes
import fcntl
import hashlib
import json
import os
import shutil
import stat
import subprocess
import tempfile
from pathlib import Path

from roboadapt.codegen.generate import CFLAGS

RECORD_SUFFIX = ".sha256"


class BuildError(RuntimeError):
    pass


class CacheError(BuildError):
    """The build cache folder is not safe to use (owner, permissions, type)."""


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise BuildError("no C compiler found (set CC)")
    return cc


def cache_dir(create: bool = True) -> Path:
    """The per-user build cache (created 0700 if missing, refused if unsafe)."""
    root = cache_location()
    if create and not os.path.lexists(root):
        root.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.mkdir(root, 0o700)
        except FileExistsError:
            pass
        else:
            os.chmod(root, 0o700)          # mkdir's mode is masked by the umask
    check_private(root)
    return root


def check_private(path: Path) -> None:
    """Refuse a cache folder owned by someone else, group/world-writable, or not a folder."""
    where = "ROBOADAPT_CACHE" if os.environ.get("ROBOADAPT_CACHE") else "build cache"
    try:
        st = os.stat(path)
        lst = os.lstat(path)
    except FileNotFoundError:
        raise CacheError(f"{where} {path}: does not exist") from None
    if not stat.S_ISDIR(st.st_mode):
        raise CacheError(f"{where} {path}: not a directory")
    uid = os.geteuid()
    if stat.S_ISLNK(lst.st_mode) and lst.st_uid != uid:
        raise CacheError(f"{where} {path}: a symbolic link owned by another user (uid {lst.st_uid})")
    if st.st_uid != uid:
        raise CacheError(f"{where} {path}: owned by another user (uid {st.st_uid}); refusing to load "
                         f"libraries from it (set ROBOADAPT_CACHE to a folder of your own)")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise CacheError(f"{where} {path}: writable by group or others (mode {stat.S_IMODE(st.st_mode):o}); "
                         f"refusing to load libraries from it (chmod 700 it, or set ROBOADAPT_CACHE)")


def source_key(src_dir: Path, flags: list[str], cc: str) -> str:
    """SHA-256 of the compiler path, the flags and every C source and header (names and bytes)."""
    h = hashlib.sha256()
    for part in (cc, " ".join(flags)):
        h.update(part.encode())
        h.update(b"\0")
    for f in sorted(Path(src_dir).glob("*.[ch]")):
        h.update(f.name.encode())
        h.update(b"\0")
        data = f.read_bytes()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


def entry_paths(src_dir: Path, name: str, extra_flags: tuple[str, ...] = ()) -> tuple[Path, Path, str]:
    """(library path, record path, key) that :func:`build_shared` uses for these sources."""
    flags = CFLAGS.split() + list(extra_flags)
    key = source_key(src_dir, flags, compiler())
    lib = cache_dir() / key[:32] / f"lib{name}.so"
    return lib, lib.with_name(lib.name + RECORD_SUFFIX), key


def _sha256_fd(fd: int) -> str:
    h = hashlib.sha256()
    os.lseek(fd, 0, os.SEEK_SET)
    while True:
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            break
        h.update(chunk)
    return h.hexdigest()


def _read_record(record: Path) -> dict | None:
    try:
        fd = os.open(record, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.geteuid() or st.st_size > 4096:
            return None
        doc = json.loads(os.read(fd, 4096).decode())
        return doc if isinstance(doc, dict) else None
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    finally:
        os.close(fd)


def _open_verified(lib: Path, key: str | None = None) -> int | None:
    """An open descriptor of ``lib`` whose bytes match its record (and key), or None."""
    rec = _read_record(lib.with_name(lib.name + RECORD_SUFFIX))
    if rec is None or (key is not None and rec.get("key") != key) or rec.get("file") != lib.name:
        return None
    try:
        fd = os.open(lib, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if stat.S_ISREG(st.st_mode) and st.st_uid == os.geteuid() and \
                not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and _sha256_fd(fd) == rec.get("sha256"):
            return fd
    except OSError:
        pass
    os.close(fd)
    return None


def _write_atomic(path: Path, data: bytes, mode: int = 0o600) -> None:
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


@contextlib.contextmanager
def _locked(folder: Path, exclusive: bool):
    """flock on ``folder/.lock``: builders take it exclusively, loaders shared, so a concurrent
    build (process pools) never replaces an entry while another process verifies and loads it."""
    fd = os.open(folder / ".lock", os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)


#: ``ROBOADAPT_SANITIZE=1`` compiles every library with these; the Python process must then
#: preload the sanitizer runtimes (``.ci/run`` shows how)
SANITIZE_FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g")


def build_shared(src_dir: Path, name: str, extra_flags: tuple[str, ...] = ()) -> Path:
    """Compile every ``*.c`` in src_dir into one shared library in the cache; return its path.

    A cached entry is reused only if its record matches the key and the library's bytes;
    anything else under the key (a planted or stale file) is replaced by a fresh build."""
    src_dir = Path(src_dir)
    sources = sorted(src_dir.glob("*.c"))
    if not sources:
        raise BuildError(f"no C sources in {src_dir}")
    flags = CFLAGS.split() + list(extra_flags)
    if os.environ.get("ROBOADAPT_SANITIZE") == "1" and not any(f.startswith("-fsanitize") for f in flags):
        flags += list(SANITIZE_FLAGS)     # every library of this process under ASan/UBSan (.ci/run's second step)
    cc = compiler()
    key = source_key(src_dir, flags, cc)
    root = cache_dir()
    out_dir = root / key[:32]
    lib = out_dir / f"lib{name}.so"
    if os.path.lexists(out_dir) and (os.path.islink(out_dir) or not out_dir.is_dir()):
        os.unlink(out_dir)                 # not ours to trust: a file or link where an entry belongs
    out_dir.mkdir(mode=0o700, exist_ok=True)
    check_private(out_dir)
    with _locked(out_dir, exclusive=True):
        fd = _open_verified(lib, key)
        if fd is not None:
            os.close(fd)
            return lib
        _compile(src_dir, sources, flags, cc, key, root, lib)
    return lib


def _compile(src_dir, sources, flags, cc, key, root, lib) -> None:
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
    try:
        cmd = [cc, *flags, "-shared", "-o", str(tmp / lib.name), *map(str, sources), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=src_dir)
        if proc.returncode != 0:
            raise BuildError(f"compilation failed:\n{' '.join(cmd)}\n{proc.stderr}")
        data = (tmp / lib.name).read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        record = lib.with_name(lib.name + RECORD_SUFFIX)
        if os.path.lexists(record):
            os.unlink(record)              # first invalidate, then replace the library, then record it
        _write_atomic(lib, data, 0o700)
        _write_atomic(record, json.dumps({"key": key, "file": lib.name, "sha256": digest,
                                          "flags": flags, "compiler": cc}).encode(), 0o600)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def load(lib: Path) -> ctypes.CDLL:
    """Load a shared library.

    A library inside the build cache is loaded only if it matches its record (hash checked on
    the very file handed to the loader); otherwise :class:`BuildError` (``build_shared``
    rebuilds such entries, so this is reached only if the entry changed in between).  A
    library outside the cache (e.g. one the user built with the generated Makefile and named
    with ``--generated``) is loaded as named."""
    lib = Path(os.path.abspath(lib))
    root = cache_location()
    if root not in lib.parents:
        return ctypes.CDLL(str(lib))
    check_private(root)
    check_private(lib.parent)
    with _locked(lib.parent, exclusive=False):
        return _load_verified(lib)


def _load_verified(lib: Path) -> ctypes.CDLL:
    fd = _open_verified(lib)
    if fd is None:
        raise BuildError(f"{lib}: does not match its recorded SHA-256; not loaded (build_shared rebuilds it)")
    try:
        # the path must still name the very file that was hashed (entries are replaced by rename,
        # which gives a new inode); the folder is private, so nobody else can swap it in between
        a, b = os.fstat(fd), os.stat(lib)
        if (a.st_dev, a.st_ino, a.st_size, a.st_mtime_ns) != (b.st_dev, b.st_ino, b.st_size, b.st_mtime_ns):
            raise BuildError(f"{lib}: changed while it was being verified; not loaded")
        return ctypes.CDLL(str(lib))
    finally:
        os.close(fd)


def cache_location() -> Path:
    """Where the cache is (``$ROBOADAPT_CACHE``, ``$XDG_CACHE_HOME/roboadapt``, ``~/.cache/roboadapt``),
    without creating or checking it."""
    env = os.environ.get("ROBOADAPT_CACHE")
    if env:
        return Path(os.path.abspath(Path(env).expanduser()))
    base = os.environ.get("XDG_CACHE_HOME")
    return Path(os.path.abspath((Path(base) if base and Path(base).is_absolute() else Path.home() / ".cache")
                                / "roboadapt"))
