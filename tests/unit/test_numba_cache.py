"""Numba's cache of the package's kernels is keyed by what each kernel compiles, by content, not by place.

An edited inlined function in another file recompiles the kernel (numba alone would run it stale);
an edit elsewhere, a second clone or another environment of the same sources load the cache.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import pytest

from swarm_env._cache import PACKAGE_ROOT, closure_digest, default_cache_dir, module_closure
from swarm_env._numba import specialise


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))


def test_a_kernels_closure_is_the_package_modules_it_imports_transitively(tmp_path: Path) -> None:
    root = tmp_path / "pkg"
    _write(root, {
        "__init__.py": "from pkg.rl import env  # the package root imports everything, the kernels read none of it\n",
        "rl/__init__.py": "",
        "rl/env.py": "from pkg.swarm.kernel import step\n",
        "physics/__init__.py": "GRAVITY = 9.81\n",
        "physics/sea.py": "from pkg import errors\nA = 1\n",
        "physics/wind.py": "from pkg.physics import GRAVITY\n",
        "errors.py": "",
        "swarm/__init__.py": "",
        "swarm/kernel.py": """\
            import math
            from pkg.physics import sea, wind
            from pkg.swarm.parts import (
                helper,  # a comment
                other as renamed,
            )
            def step():
                from pkg.swarm import lazy  # imported where it is used: a dependency too
            """,
        "swarm/parts.py": "from ..physics.sea import A  # relative\n",
        "swarm/lazy.py": "",
        "swarm/unused.py": "",
    })  # fmt: skip
    closure = {p.relative_to(root).as_posix() for p in module_closure(root / "swarm/kernel.py", root)}
    assert closure == {
        "swarm/kernel.py", "physics/sea.py", "physics/wind.py", "physics/__init__.py", "errors.py",
        "swarm/parts.py", "swarm/lazy.py",
    }  # fmt: skip
    before = closure_digest(root / "swarm/kernel.py", root)
    (root / "swarm/unused.py").write_text("B = 2\n")  # outside the closure
    (root / "rl/env.py").write_text("# the RL layer edited\n")
    assert closure_digest(root / "swarm/kernel.py", root) == before
    (root / "physics/sea.py").write_text("from pkg import errors\nA = 2\n")  # an inlined helper, two files away
    assert closure_digest(root / "swarm/kernel.py", root) != before
    (root / "physics/sea.py").write_text("from pkg import errors\nA = 1\n")
    assert closure_digest(root / "swarm/kernel.py", root) == before
    copy = tmp_path / "clone" / "pkg"
    shutil.copytree(root, copy)  # another place, new mtimes: the same digest
    assert closure_digest(copy / "swarm/kernel.py", copy) == before


def test_the_simulators_step_depends_on_the_physics_not_on_the_rl_layer() -> None:
    closure = {p.relative_to(PACKAGE_ROOT).as_posix() for p in module_closure(PACKAGE_ROOT / "swarm/kernel.py",
                                                                              PACKAGE_ROOT)}  # fmt: skip
    assert {"physics/sea.py", "physics/wind.py", "physics/quadrotor.py", "swarm/touchdown.py"} <= closure
    assert not {p for p in closure if p.startswith("rl/")}
    assert "__init__.py" not in closure  # the lazy package root names the RL env under TYPE_CHECKING only


# A package with a kernel that inlines a helper from another file, run in a child process with the
# package's locator registered: prints the kernel's value and whether it was loaded from the cache.
_CHILD = """
import sys
from pathlib import Path
from swarm_env import _cache
_cache.register_package(Path(sys.argv[1]))
sys.path.insert(0, str(Path(sys.argv[1]).parent))
from toypkg.kernel import step
value = step(1.0)
print(value, step.stats.cache_hits and 'hit' or 'miss', type(step._cache._impl.locator).__name__)
"""

_TOY = {
    "__init__.py": "",
    "helper.py": """\
        import numba as nb
        @nb.njit(inline="always")
        def scale(x):
            return 2.0 * x
        """,
    "kernel.py": """\
        import numba as nb
        from toypkg.helper import scale
        @nb.njit(cache=True)
        def step(x):
            return scale(x) + 1.0
        """,
    "unrelated.py": "A = 1\n",
}


def _run(package: Path, cache: Path) -> list[str]:
    env = {k: val for k, val in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(cache)
    out = subprocess.run([sys.executable, "-c", _CHILD, str(package)], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_an_edited_inlined_helper_recompiles_and_a_fresh_clone_loads_the_cache(tmp_path: Path) -> None:
    package, cache = tmp_path / "a" / "toypkg", tmp_path / "cache"
    _write(package, _TOY)
    assert _run(package, cache) == ["3.0", "miss", "SourceClosureLocator"]
    assert _run(package, cache) == ["3.0", "hit", "SourceClosureLocator"]
    (package / "unrelated.py").write_text("A = 2\n")  # an edit outside the kernel's closure
    assert _run(package, cache)[:2] == ["3.0", "hit"]
    clone = tmp_path / "b" / "toypkg"
    shutil.copytree(package, clone)  # a second clone: another directory, new mtimes, same sources
    assert _run(clone, cache)[:2] == ["3.0", "hit"]
    _write(package, {"helper.py": _TOY["helper.py"].replace("2.0 * x", "3.0 * x")})
    assert _run(package, cache)[:2] == ["4.0", "miss"]  # numba alone would load 3.0 from the kernel's file
    assert _run(clone, cache)[:2] == ["3.0", "hit"]  # the other version stays cached beside it
    assert _run(package, cache)[:2] == ["4.0", "hit"]
    kernels = sorted(p.name for p in (cache / "swarm-landing" / "numba" / "toypkg").iterdir())
    assert len(kernels) == 2 and all(name.startswith("kernel-") for name in kernels)


def _cache_dir_in_child(env: dict[str, str]) -> str:
    code = "import swarm_env, numba; print(swarm_env.NUMBA_CACHE_DIR, numba.config.CACHE_DIR)"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout


def test_numba_caches_under_the_users_cache_directory_unless_the_user_chose(tmp_path: Path) -> None:
    env = {k: val for k, val in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    ours, numba_dir = _cache_dir_in_child(env).split()
    assert ours == numba_dir == str(tmp_path / "swarm-landing" / "numba")
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    ours, numba_dir = _cache_dir_in_child(env).split()
    assert ours == "None" and numba_dir == str(tmp_path / "mine")


def test_the_default_cache_directory_follows_xdg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path / "swarm-landing" / "numba"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir() == Path.home() / ".cache" / "swarm-landing" / "numba"


# a branch that cannot be typed: compiled, it would fail; pruned, it is never typed
UNTYPABLE_ON = 1


def _flagged(x: float) -> float:
    model_on = UNTYPABLE_ON
    if model_on:
        return math.sqrt("not a number")  # type: ignore[arg-type]
    return 2.0 * x


def test_a_specialised_variant_never_types_the_branches_its_constants_turn_off() -> None:
    off = numba.njit(specialise(_flagged, "_flagged_off", {"UNTYPABLE_ON": 0}))
    assert off(1.5) == 3.0 and off.__qualname__ == "_flagged_off"
    on = numba.njit(specialise(_flagged, "_flagged_on", {"UNTYPABLE_ON": 1}))
    with pytest.raises(numba.core.errors.TypingError):
        on(1.5)
    assert _flagged.__globals__["UNTYPABLE_ON"] == 1  # the module's globals are untouched
