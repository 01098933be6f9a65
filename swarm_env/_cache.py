"""Numba's on-disk cache for the package's kernels, keyed by the content of what each kernel compiles.

Numba keys a cached kernel by the file that defines it, not by the functions it inlines from
other files: after an edit of, say, ``physics/sea.py``, the simulator's step in ``swarm/kernel.py``
would load its old machine code and run the old sea, silently. And it files the cache under a
hash of the source directory's absolute path, so a second clone of the very same sources, or the
same release installed in another virtual environment, compiles everything again.

So the package gives numba its own cache locator for its modules (:class:`SourceClosureLocator`):

* a kernel's *stamp* is a SHA-256 over the content of its module and of every module of the
  package that the module imports, transitively (its *closure*: ``swarm/kernel.py`` imports the
  physics it inlines), and of the package's data files; an edited dependency changes the stamp,
  so the kernel compiles afresh; an edit elsewhere (the RL layer, the tools) leaves it cached;
* the cache directory is named by the module's path inside the package and that stamp, never by
  where the package is on disk, so a fresh clone or another environment of unchanged sources
  loads the cache, and kernels of different versions sit side by side.

Unless the user chose a cache directory (``NUMBA_CACHE_DIR``), numba is pointed at
``$XDG_CACHE_HOME/swarm-landing/numba`` (``~/.cache`` by default); the package's kernels go under
``swarm_env/`` there. Importing this module imports no numba: the locator is handed to numba when
numba's caching module is first imported (``swarm-land --help`` loads no numba).

A first run of new sources compiles for about a minute. A program that wants to say so (the
``swarm-land`` command does) registers a printer with :func:`announce_compilation`; the first
compilation of the process (a cache miss: loading from the cache is no compilation) calls it
once. The library itself prints nothing.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import os
import re
import sys
import types
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "PACKAGE_ROOT",
    "SourceClosureLocator",
    "announce_compilation",
    "closure_digest",
    "compilation_started",
    "configure_numba_cache",
    "module_closure",
    "register_package",
]

#: The directory of the ``swarm_env`` package's sources.
PACKAGE_ROOT = Path(__file__).resolve().parent
#: Package roots whose numba kernels the locator serves, name -> directory (see :func:`register_package`).
_PACKAGES: dict[str, Path] = {PACKAGE_ROOT.name: PACKAGE_ROOT}
#: Called once, with a one-line note, at the first compilation (see the module doc).
_announce: list[Callable[[str], None]] = []


def register_package(root: Path) -> None:
    """Have the cache locator serve the numba kernels of the package at ``root`` too (its name is the directory's).

    The package's own kernels are served already; tests register a small package of their own.
    """
    root = Path(root).resolve()
    _PACKAGES[root.name] = root
    _package_of.cache_clear()


@functools.lru_cache(maxsize=4096)
def _package_of(path: str) -> tuple[str, Path] | None:
    resolved = Path(path).resolve()
    for name, root in _PACKAGES.items():
        if resolved.is_relative_to(root):
            return name, root
    return None


def _module_file(root: Path, dotted: str) -> Path | None:
    """The source file of module ``dotted`` (``pkg.sub.mod``) of the package at ``root``, or ``None``."""
    rel = Path(*dotted.split(".")[1:])
    candidates = (root / rel.with_suffix(".py"), root / rel / "__init__.py") if rel.parts else (root / "__init__.py",)
    return next((c for c in candidates if c.is_file()), None)


#: ``from MODULE import NAMES`` (NAMES possibly in parentheses over several lines) and ``import MODULES``, at a
#: line's start: a text scan rather than a parse (parsing the package's closure costs a second at import);
#: it errs on the safe side (an import in a docstring or under ``if TYPE_CHECKING:`` counts too).
_FROM_IMPORT = re.compile(r"^[ \t]*from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.MULTILINE)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n]+)", re.MULTILINE)


def _names(text: str) -> list[str]:
    """The imported names of an import list: ``a as b, c`` -> ``["a", "c"]`` (comments and parentheses dropped)."""
    text = re.sub(r"#[^\n]*", "", text).strip("() \t\n\\")
    return [item.split()[0] for item in text.replace("\n", " ").split(",") if item.split()]


def _imported_files(source: str, root: Path, base: tuple[str, ...]) -> set[Path]:
    """The package's module files that a source imports (``base``: the file's package, for relative imports).

    ``from pkg.physics import deck`` reads the module ``pkg/physics/deck.py``; ``from pkg.x import NAME`` reads
    ``pkg/x.py`` (or ``pkg/x/__init__.py`` when NAME is defined there); ``import pkg.a.b`` reads ``pkg/a/b.py``.
    """
    package = root.name
    dotted: list[str] = []
    for match in _FROM_IMPORT.finditer(source):
        module = match.group(1)
        level = len(module) - len(module.lstrip("."))
        if level:  # relative: resolved against the importing file's package
            rest = module[level:]
            module = ".".join((package, *base[: len(base) - level + 1], *([rest] if rest else [])))
        for name in _names(match.group(2)):
            dotted.append(f"{module}.{name}" if _module_file(root, f"{module}.{name}") else module)
    for match in _IMPORT.finditer(source):
        dotted.extend(_names(match.group(1)))
    found: set[Path] = set()
    for name in dotted:
        if name == package or name.startswith(package + "."):
            target = _module_file(root, name)
            if target is not None:
                found.add(target)
    return found


@functools.lru_cache(maxsize=1024)
def _imports(path: Path, root: Path, stamp: tuple[int, int]) -> frozenset[Path]:
    """The package's modules that the file at ``path`` imports (``stamp``: its mtime and size, for the memo)."""
    del stamp  # part of the memo's key only: an edited file is read again
    source = path.read_text(encoding="utf-8", errors="replace")
    return frozenset(_imported_files(source, root, path.parent.relative_to(root).parts))


@functools.lru_cache(maxsize=4096)
def _file_digest(path: Path, stamp: tuple[int, int]) -> bytes:
    del stamp  # part of the memo's key only
    return hashlib.sha256(path.read_bytes()).digest()


def module_closure(path: Path, root: Path) -> list[Path]:
    """The file at ``path`` and every module of the package at ``root`` that it imports, transitively, sorted.

    A package's ``__init__`` counts only when a name defined there is imported from it
    (``from pkg.physics import NAME``), not for its submodules: the kernels never read the package roots.
    """
    start = Path(path).resolve()
    seen = {start}
    todo = [start]
    while todo:
        current = todo.pop()
        st = current.stat()
        for dep in _imports(current, root, (st.st_mtime_ns, st.st_size)):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return sorted(seen)


def _data_files(root: Path) -> list[Path]:
    """The package's files other than Python sources and bytecode (a kernel's tables may come from them)."""
    return sorted(
        p for p in root.rglob("*")
        if p.is_file() and p.suffix not in (".py", ".pyc", ".pyi") and "__pycache__" not in p.parts
    )  # fmt: skip


def closure_digest(path: Path, root: Path) -> str:
    """SHA-256 (hex) over the package-relative names and contents of :func:`module_closure` and the data files."""
    digest = hashlib.sha256()
    for file in (*module_closure(path, root), *_data_files(root)):
        st = file.stat()
        digest.update(file.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(_file_digest(file, (st.st_mtime_ns, st.st_size)))
    return digest.hexdigest()


@functools.lru_cache(maxsize=256)
def _stamp_of_module(path: Path, root: Path) -> str:
    """:func:`closure_digest`, once per module and process: numba stamps every kernel of a module when it is
    decorated, at import (a hundred kernels in a dozen modules), and sources edited under a running process
    are not recompiled by numba either."""
    return closure_digest(path, root)


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/swarm-landing/numba`` (``~/.cache`` when ``XDG_CACHE_HOME`` is unset)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "swarm-landing" / "numba"


def _make_locator_class() -> type:
    """:class:`SourceClosureLocator`, built on numba's locator base once numba's caching module is loaded."""
    from numba.core import caching, config

    class _SourceClosureLocator(caching._CacheLocator):
        """Numba's cache for a kernel of a registered package: stamped by its closure's content, filed by its
        path inside the package (see the module doc)."""

        def __init__(self, py_func: types.FunctionType, py_file: str, package: tuple[str, Path]) -> None:
            name, root = package
            source = Path(py_file).resolve()
            self._lineno = py_func.__code__.co_firstlineno
            self._stamp = _stamp_of_module(source, root)
            rel = source.relative_to(root)
            # numba's own choice of directory when none is configured: __pycache__ beside the source
            chosen = getattr(config, "CACHE_DIR", "")  # set from NUMBA_CACHE_DIR at numba's import
            base = Path(chosen) / name if chosen else source.parent / "__pycache__" / name
            self._cache_path = str(base.joinpath(*rel.parent.parts) / f"{rel.stem}-{self._stamp[:16]}")

        def get_cache_path(self) -> str:
            return self._cache_path

        def get_source_stamp(self) -> str:
            return self._stamp

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func: types.FunctionType, py_file: str) -> Any:
            package = _package_of(py_file) if os.path.exists(py_file) else None
            if package is None:
                return None  # not ours: numba's own locators
            try:
                self = cls(py_func, py_file, package)
                self.ensure_cache_path()
            except (OSError, ValueError):
                return None  # an unwritable cache or an unreadable closure: numba's own locators
            return self

    _SourceClosureLocator.__name__ = _SourceClosureLocator.__qualname__ = "SourceClosureLocator"
    return _SourceClosureLocator


#: The locator class, once numba's caching module has been imported (``None`` before).
SourceClosureLocator: type | None = None


def _install_locator() -> None:
    """Put :class:`SourceClosureLocator` first among numba's cache locators (numba's caching module is loaded)."""
    global SourceClosureLocator
    from numba.core import caching

    if SourceClosureLocator is None:
        SourceClosureLocator = _make_locator_class()
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")  # noqa: B009 (its name before numba 0.61)
    locators = impl._locator_classes
    if SourceClosureLocator not in locators:
        locators.insert(0, SourceClosureLocator)


class _AfterNumbaCaching(importlib.abc.MetaPathFinder):
    """Installs the locator right after numba's caching module executes: before any kernel is decorated,
    without importing numba before something else does."""

    _TARGET = "numba.core.caching"

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != self._TARGET:
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        execute = loader.exec_module

        def exec_module(module: types.ModuleType) -> None:
            execute(module)
            _install_locator()

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def _hook_numba() -> None:
    if "numba.core.caching" in sys.modules:
        _install_locator()
    elif not any(isinstance(f, _AfterNumbaCaching) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterNumbaCaching())


def configure_numba_cache() -> Path | None:
    """Point numba's cache at the package's directory and hand numba the package's locator (see the module doc).

    Returns:
        The directory, or ``None`` when the user set ``NUMBA_CACHE_DIR`` (the package's kernels are cached
        under ``swarm_env/`` there) or no cache directory can be created (they go to ``__pycache__``).
    """
    _hook_numba()
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    directory = default_cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(directory, os.W_OK):
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(directory)  # child processes (Ray workers...) share it
    if "numba" in sys.modules:  # numba read its configuration when it was imported
        sys.modules["numba"].config.CACHE_DIR = str(directory)
    return directory


def announce_compilation(printer: Callable[[str], None] | None) -> None:
    """Have ``printer`` called with a one-line note at this process's first kernel compilation (``None``: silence)."""
    _announce[:] = [] if printer is None else [printer]


def compilation_started(function: str) -> None:
    """Numba is compiling ``function`` (a cache miss): the first time, tell the registered printer."""
    if not _announce:
        return
    printer = _announce.pop()
    where = os.environ.get("NUMBA_CACHE_DIR") or "__pycache__"
    printer(
        f"note: compiling the simulator's kernels for these sources (about a minute on a first run, once; "
        f"cached in {where}; first: {function})"
    )
