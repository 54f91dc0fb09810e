"""Compile the numba kernels once into numba's on-disk cache (``make venv`` runs this).

Each learner module with compiled kernels offers a ``warm_up()`` that calls its
kernels on tiny inputs; numba (``@njit(cache=True)``) then writes the machine code
next to the sources (``__pycache__``), and every later process loads it instead of
compiling (seconds per kernel). Calling it again, or at run time, is harmless: it
loads the cached code and returns in well under a second.

Run: ``python -m ermtrace.warmup`` (prints what it warmed and how long it took).
"""

from __future__ import annotations

import importlib
import time

#: Modules whose ``warm_up()`` compiles kernels (a module without one is skipped).
MODULES = (
    "ermtrace.learners.nbc",
    "ermtrace.learners.c45",
)


def warm_up() -> list[tuple[str, float]]:
    """Call every ``warm_up()`` of :data:`MODULES`; ``[(module, seconds)]``."""
    done = []
    for name in MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue  # a module that was renamed or folded into another
        fn = getattr(module, "warm_up", None)
        if fn is None:
            continue
        start = time.perf_counter()
        fn()
        done.append((name, time.perf_counter() - start))
    return done


def main() -> None:
    start = time.perf_counter()
    done = warm_up()
    names = ", ".join(f"{n} {t:.1f} s" for n, t in done) or "no kernels"
    print(
        f"numba kernels compiled or loaded from the cache: {names} "
        f"(total {time.perf_counter() - start:.1f} s)"
    )


if __name__ == "__main__":
    main()
