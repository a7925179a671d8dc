"""Compile the pure core of susano_ai with mypyc, into a separate folder (optional; issue 15).

    python tools/compile_core.py            build build/compiled/ unless it is up to date
    python tools/compile_core.py --check    exit 0 when build/compiled/ matches the sources, else 1
    python tools/compile_core.py --path     print the folder to put first on PYTHONPATH (when fresh)

The folder holds a copy of the whole package (``susano_ai/``, with the profiles of ``config/`` as
``susano_ai/profiles``, as in the wheel) in which the modules of ``MODULES`` are extension
modules built by mypyc; the others are the same ``.py`` files. With the folder first on
``PYTHONPATH`` the program runs compiled (``./dev compiled ARGS`` does that); without it, the
interpreted modules of the checkout, as always. Never in place: a stale ``.so`` next to an edited
``.py`` would silently shadow the edit.

The folder is tied to the sources by a key: the SHA-256 of every file of the package and of
``config/``, of this module list, of the Python version and ABI and of mypy's version (written
to ``build/compiled/KEY``). Any edit makes it stale: ``--check`` then fails and ``./dev`` rebuilds
it. Builds are kept in a cache, ``$SUSANO_AI_COMPILE_CACHE`` or ``~/.cache/susano-ai/compiled``
(the last ``KEEP`` of them, one folder per key), so a fresh clone of the same sources, or going
back to them, only copies. The build needs a C compiler and Python's headers; without them it
says so and exits 2 (the program stays interpreted).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "susano_ai"
PROFILES = ROOT / "config"
OUT = ROOT / "build" / "compiled"
KEEP = 4  # builds kept in the cache

# The pure core: decoding and tracking, the planner, the rules layer, the tick, the payload, and
# the small value modules the compiled code builds every tick (the radio command, the tick
# record, the unit conversions) and the records replay converts (about 3 % off the tick, 3 % off
# replay, measured). Not here: the game layer (tick/play/: numpy-bound, no gain measured; and
# mypyc 2.4 fails on plays.py), the edges, the recorder's writer, the commands; nor world.py
# and field.py: as mypyc classes their float fields are boxed anew on every read from interpreted
# code, which made the game layer slower (about 5 %) than compiling them made the core faster.
MODULES = (
    "susano_ai/tracker.py",
    "susano_ai/vision/frames.py",
    "susano_ai/vision/codec.py",
    "susano_ai/planner/types.py",
    "susano_ai/planner/dpl.py",
    "susano_ai/planner/speed.py",
    "susano_ai/planner/penalty.py",
    "susano_ai/planner/avoidance.py",
    "susano_ai/planner/steps.py",
    "susano_ai/planner/planner.py",
    # the improved mode: its TrackState subclasses the compiled PlannerState, which an
    # interpreted class may not
    "susano_ai/planner/route.py",
    "susano_ai/planner/track.py",
    "susano_ai/planner/improved.py",
    "susano_ai/radio/types.py",
    "susano_ai/radio/payload.py",
    "susano_ai/units.py",
    "susano_ai/tick/record.py",
    "susano_ai/tick/constraints.py",
    "susano_ai/tick/game.py",
    "susano_ai/tick/goals.py",
    "susano_ai/tick/ingest.py",
    "susano_ai/tick/core.py",
    # the recording's records: replay converts every tick record back and forth
    "susano_ai/recording/records.py",
)


def _files(folder: Path) -> list[Path]:
    return sorted(
        p
        for p in folder.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and not p.name.endswith((".so", ".pyd"))
    )


def source_key() -> str:
    """The key of the sources a build is made from (module docstring)."""
    import mypy.version

    h = hashlib.sha256()
    abi = f"{sys.version} {sysconfig.get_config_var('EXT_SUFFIX')} mypy {mypy.version.__version__}"
    h.update(abi.encode())
    h.update("\n".join(MODULES).encode())
    for base in (PACKAGE, PROFILES):
        for p in _files(base):
            h.update(str(p.relative_to(ROOT)).encode() + b"\0")
            h.update(p.read_bytes() + b"\0")
    return h.hexdigest()


def fresh(out: Path = OUT, key: str | None = None) -> bool:
    stamp = out / "KEY"
    return stamp.is_file() and stamp.read_text().strip() == (key or source_key())


def compiler_problem() -> str | None:
    """Why a build cannot be made here, or None."""
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    if shutil.which(cc.split()[0]) is None:
        return f"no C compiler ({cc.split()[0]!r} not found)"
    include = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if not include.is_file():
        return f"no Python headers ({include} missing; install python3-dev)"
    return None


def _copy_sources(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.so", "*.pyd")
    shutil.copytree(PACKAGE, dest / "susano_ai", ignore=ignore)
    shutil.copytree(PROFILES, dest / "susano_ai" / "profiles", ignore=ignore)


def _build(dest: Path) -> None:
    """Compile ``MODULES`` in the copy of the sources in ``dest``, in place in that copy."""
    env = {**os.environ, "MYPY_CACHE_DIR": str(dest / ".mypy_cache")}
    done = subprocess.run(
        [sys.executable, "-m", "mypyc", *MODULES],
        cwd=dest,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        sys.stderr.write(done.stdout[-4000:] + done.stderr[-4000:])
        raise SystemExit(f"compile_core: mypyc failed (exit {done.returncode})")
    for junk in ("build", ".mypy_cache"):
        shutil.rmtree(dest / junk, ignore_errors=True)
    for path in (dest / "susano_ai").rglob("*.c"):
        path.unlink()


def cache_dir() -> Path:
    env = os.environ.get("SUSANO_AI_COMPILE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "susano-ai" / "compiled"


def _install(src: Path, out: Path) -> None:
    """Replace ``out`` with a copy of ``src`` (a new folder renamed over the old one)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".compiled-", dir=out.parent))
    shutil.rmtree(tmp)
    shutil.copytree(src, tmp, symlinks=True)
    old = out.with_name(out.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if out.exists():
        out.rename(old)
    tmp.rename(out)
    shutil.rmtree(old, ignore_errors=True)


def _trim(cache: Path) -> None:
    builds = sorted(
        (p for p in cache.iterdir() if p.is_dir() and (p / "KEY").is_file()),
        key=lambda p: p.stat().st_mtime,
    )
    for old in builds[:-KEEP]:
        shutil.rmtree(old, ignore_errors=True)


def build(out: Path = OUT, use_cache: bool = True) -> str:
    """Make ``out`` up to date; returns what was done ("up to date", "from the cache", "built
    in N s")."""
    key = source_key()
    if fresh(out, key):
        return "up to date"
    cache = cache_dir()
    cached = cache / key
    if use_cache and fresh(cached, key):
        _install(cached, out)
        os.utime(cached)
        return f"from the cache ({cached})"
    problem = compiler_problem()
    if problem is not None:
        raise SystemExit(2) from RuntimeError(problem)
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="susano-compile-") as tmp:
        dest = Path(tmp) / "compiled"
        for _ in range(3):  # a copy that matches its key (the sources may be edited meanwhile)
            shutil.rmtree(dest, ignore_errors=True)
            dest.mkdir()
            _copy_sources(dest)
            again = source_key()
            if again == key:
                break
            key = again
        else:
            raise SystemExit("compile_core: the sources keep changing; run it again")
        cached = cache / key
        _build(dest)
        (dest / "KEY").write_text(key + "\n")
        _install(dest, out)
        if use_cache:
            try:
                cache.mkdir(parents=True, exist_ok=True)
                if not cached.exists():
                    shutil.copytree(dest, cached)
                _trim(cache)
            except OSError as exc:  # a read-only home: the build still stands
                print(f"compile_core: not cached ({exc})", file=sys.stderr)
    return f"built in {time.monotonic() - t0:.0f} s"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 unless up to date")
    parser.add_argument("--path", action="store_true", help="print the folder when up to date")
    parser.add_argument("--no-cache", action="store_true", help="neither read nor fill the cache")
    parser.add_argument("--out", type=Path, default=OUT, help=f"the folder (default {OUT})")
    args = parser.parse_args(argv)
    if args.check or args.path:
        ok = fresh(args.out)
        if args.path and ok:
            print(args.out)
        elif not ok:
            print(f"compile_core: {args.out} is missing or stale", file=sys.stderr)
        return 0 if ok else 1
    try:
        what = build(args.out, use_cache=not args.no_cache)
    except SystemExit as exc:
        if exc.code == 2 and isinstance(exc.__cause__, RuntimeError):
            print(f"compile_core: not compiled: {exc.__cause__}", file=sys.stderr)
        raise
    print(f"compile_core: {args.out}: {what}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
