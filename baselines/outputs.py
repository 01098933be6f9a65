"""Output directories that hold exactly one run's outputs, written as transactions.

Each command that writes a directory (``swarm-land reproduce``, ``swarm-land eval``,
``swarm-land robustness``...) keeps a manifest in it, :data:`MANIFEST`
(``.swarm-land-manifest.json``: the command's kind and the names of the files it wrote). Before
it computes anything the command *claims* the directory (:func:`claim_output_dir`), which
changes nothing:

* missing or empty: the new run is written there;
* one of the command's own earlier runs (a manifest of its kind, and nothing in the directory
  that the manifest does not list): the new run replaces it whole;
* anything else is refused, with one line naming the directory and the ways out (another
  ``--out``, or ``--overwrite``, which moves the directory aside to
  ``DIR.replaced-YYYYmmdd-HHMMSS``; nothing is deleted). That includes a directory without a
  manifest, whatever its files are called (it is the user's directory, even if it holds a
  ``metrics.json``), a run directory holding files its run did not write, and a manifest whose
  entries are not plain names inside the directory (``../x``, ``/abs/x``, ``a/b``: a manifest
  copied from elsewhere must never name what a new run deletes).

A run is a transaction (:class:`OutputDir`): :meth:`OutputDir.open` makes a hidden staging
directory beside the target (``.DIR.swarm-land-new-*``), the command writes its files there, and
:meth:`OutputDir.commit` writes the manifest and swaps the staging directory in (an atomic
exchange of the two directories where the system offers one, ``renameat2(RENAME_EXCHANGE)`` on
Linux; else two renames with Ctrl-C held off between them). Only then are the earlier run's
files, the ones its manifest lists, removed. A run that fails or is interrupted before the
commit leaves the directory as it was and removes its staging directory; a reader of ``DIR``
sees the old run or the new one, whole. A file the command did not write is never touched.

:func:`ensure_writable` checks that a directory can be created and written (by creating and
removing a probe file in it, or in its nearest existing parent) so that an unwritable
``--out`` fails before the computation, not after it.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from baselines.io import write_json_atomic
from swarm_env.errors import ConfigError

__all__ = [
    "MANIFEST",
    "OutputDir",
    "UnsafeManifestError",
    "check_manifest_entry",
    "claim_output_dir",
    "ctrl_c_held",
    "ensure_writable",
    "has_files",
    "move_aside",
    "read_manifest",
    "write_manifest",
]

#: The manifest's file name, in every output directory.
MANIFEST = ".swarm-land-manifest.json"
_FORMAT = 1
_STAGING = "swarm-land-new"
_OLD = "swarm-land-old"


class UnsafeManifestError(ConfigError):
    """A manifest entry that is not a plain name inside its directory (``../x``, ``/abs/x``, ``a/b``).

    Attributes:
        entry: the entry.
    """

    def __init__(self, manifest: Path, entry: object) -> None:
        super().__init__(
            f"{manifest}: expected the names of files inside {manifest.parent}, got {entry!r} "
            "(a manifest copied from elsewhere?)"
        )
        self.entry = entry


def check_manifest_entry(manifest: Path, entry: object) -> str:
    """``entry`` if it is a plain file name inside the manifest's directory.

    Raises:
        UnsafeManifestError: for anything else: not a string, empty, ``.``, ``..``, an absolute path
            or a path with a separator (``a/b``, ``a\\b``), or a NUL byte.
    """
    if (
        not isinstance(entry, str)
        or entry in ("", ".", "..")
        or "/" in entry
        or "\\" in entry
        or "\0" in entry
        or os.path.isabs(entry)
        or os.path.basename(entry) != entry
    ):
        raise UnsafeManifestError(manifest, entry)
    return entry


def ensure_writable(directory: Path, option: str = "--out") -> None:
    """Check that ``directory`` exists or can be created, and that files can be written in it.

    Creates and removes one probe file (in ``directory``, or in its nearest existing parent when
    it is missing); creates no directory.

    Raises:
        ConfigError: naming ``option`` and the directory, when it cannot be written.
    """
    existing = Path(directory)
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"argument {option}: cannot create the directory {directory}: {existing} is a file")
    try:
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".swarm-land-write-check-")
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        if existing == Path(directory):
            raise ConfigError(f"argument {option}: cannot write to the directory {directory} ({reason})") from None
        raise ConfigError(
            f"argument {option}: cannot create the directory {directory}: {existing} is not writable ({reason})"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def has_files(directory: Path) -> bool:
    """Whether ``directory`` (missing is fine) holds any file, at any depth (empty directories do not count)."""
    if not directory.is_dir():
        return False
    return any(not p.is_dir() for p in directory.rglob("*"))


def read_manifest(directory: Path) -> dict[str, Any] | None:
    """The manifest of ``directory``, or ``None`` when it has none or an unreadable one.

    Raises:
        UnsafeManifestError: for an entry that is not a plain name inside ``directory`` (a
            :class:`~swarm_env.errors.ConfigError`): such a directory is refused, never used.
    """
    path = directory / MANIFEST
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("kind"), str) or not isinstance(data.get("files"), list):
        return None
    data["files"] = [check_manifest_entry(path, entry) for entry in data["files"]]
    return data


def write_manifest(directory: Path, kind: str, files: Iterable[str]) -> Path:
    """Write ``directory``'s manifest: the command ``kind`` and the names of the files it owns there.

    Raises:
        UnsafeManifestError: for a name that is not a plain name inside ``directory``.
    """
    manifest = directory / MANIFEST
    names = sorted(dict.fromkeys(check_manifest_entry(manifest, str(f)) for f in files if str(f) != MANIFEST))
    return write_json_atomic(manifest, {"kind": kind, "format": _FORMAT, "files": names})


def _replaced_name(directory: Path) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    candidate = directory.with_name(f"{directory.name}.replaced-{stamp}")
    k = 2
    while candidate.exists() or candidate.is_symlink():
        candidate = directory.with_name(f"{directory.name}.replaced-{stamp}-{k}")
        k += 1
    return candidate


def _holds_cwd(directory: Path) -> bool:
    resolved = directory.resolve()
    cwd = Path.cwd().resolve()
    return cwd == resolved or resolved in cwd.parents


def move_aside(directory: Path, option: str = "--out") -> Path:
    """Rename ``directory`` to ``DIR.replaced-YYYYmmdd-HHMMSS`` beside it and return the new path.

    Raises:
        ConfigError: when ``directory`` is the working directory or holds it.
    """
    if _holds_cwd(directory):
        raise ConfigError(
            f"argument {option}: --overwrite would move aside {directory}, which holds the working directory; "
            "choose another --out"
        )
    target = _replaced_name(directory)
    os.replace(directory, target)
    return target


@contextlib.contextmanager
def ctrl_c_held() -> Iterator[None]:
    """Hold off Ctrl-C (in the main thread) while the block runs; a Ctrl-C that came is raised after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.getsignal(signal.SIGINT)
    if previous is None:  # a handler installed from C: leave it be
        yield
        return
    signal.signal(signal.SIGINT, lambda signum, _frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


_RENAME_EXCHANGE, _AT_FDCWD = 2, -100


def _exchange_atomic(a: Path, b: Path) -> bool:
    """Swap two directories in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False where unavailable."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    renameat2.restype = ctypes.c_int
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: the file system cannot; fall back
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap(staging: Path, target: Path) -> Path:
    """Put ``staging`` at ``target`` and return where ``target``'s former contents are now."""
    if _exchange_atomic(staging, target):
        return staging
    old = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.{_OLD}-"))
    os.rmdir(old)  # a fresh name for the old run; the caller holds Ctrl-C off across the two renames
    os.rename(target, old)
    os.rename(staging, target)
    return old


@dataclass
class OutputDir:
    """A claimed output directory and the transaction writing it (see the module doc).

    Use it as ``with claim as directory: ...write into directory...; claim.commit(written)``:
    leaving the block without a commit (an error, Ctrl-C) discards what was written.

    Attributes:
        path: the directory.
        kind: the command writing it (``"eval"``, ``"reproduce"``...).
        previous: names of the files of the earlier run of this kind, removed once the new run is in.
        foreign: whether the directory holds something else, to be moved aside (``--overwrite``).
        moved_to: where the earlier contents went, once :meth:`commit` moved them aside.
        staging: where the new run is being written, between :meth:`open` and :meth:`commit`.
    """

    path: Path
    kind: str
    previous: tuple[str, ...] = ()
    foreign: bool = False
    moved_to: Path | None = None
    staging: Path | None = None
    _listed: set[str] = field(default_factory=set, repr=False)

    @property
    def _real(self) -> Path:
        """The directory itself (through a symbolic link ``--out``), where the swap happens."""
        return Path(os.path.realpath(self.path))

    def open(self) -> Path:
        """Start the transaction: make the staging directory beside the target and return it."""
        if self.staging is None:
            real = self._real
            real.parent.mkdir(parents=True, exist_ok=True)
            self.staging = Path(tempfile.mkdtemp(dir=real.parent, prefix=f".{real.name}.{_STAGING}-"))
        return self.staging

    def discard(self) -> None:
        """Drop what was written since :meth:`open` (nothing of the target is touched)."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None

    def __enter__(self) -> Path:
        return self.open()

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.discard()  # committed: nothing left to drop; else: the run did not finish

    def commit(self, written: Sequence[Path]) -> list[Path]:
        """Write the manifest of the files just written and swap the new run in whole.

        Args:
            written: the files written, each directly in the directory :meth:`open` returned.

        Returns:
            The files' paths in the output directory, in ``written`` order.

        Raises:
            ValueError: for a file written elsewhere, or a commit without :meth:`open`.
            ConfigError: when the directory changed since it was claimed into something the new
                run may not replace (the new run is then left in :attr:`staging`, named).
        """
        staging = self.staging
        if staging is None:
            raise ValueError("OutputDir.commit(): expected open() first")
        names = []
        for p in written:
            if Path(p).parent.resolve() != staging.resolve():
                raise ValueError(f"OutputDir.commit(): expected files written in {staging}, got {p}")
            names.append(Path(p).name)
        write_manifest(staging, self.kind, names)
        with ctrl_c_held():  # the swap and the bookkeeping of what is where go together
            old = self._install(staging, self._real)
            if old is not None:
                self._remove_old_run(old)
        return [self.path / name for name in names]

    def _install(self, staging: Path, real: Path) -> Path | None:
        """Put the staging directory at ``real``; return where an earlier run of this kind now is (to remove)."""
        if not real.exists():
            os.rename(staging, real)
            self.staging = None
            return None
        if real.is_dir() and not os.listdir(real):
            os.rmdir(real)
            os.rename(staging, real)
            self.staging = None
            return None
        if self.foreign:  # the user's files go to a name the message gives, then the new run comes in
            self.moved_to = move_aside(real)
            os.rename(staging, real)
            self.staging = None
            return None
        try:
            state = _inspect(real, self.kind)
        except UnsafeManifestError:
            state = "other"
        if state != "ours":
            self.staging = None  # keep the new run where it is: the message names it
            raise ConfigError(
                f"{self.path} changed while the run was being written (it now holds files this run may not "
                f"replace); the new run is in {staging}"
            )
        self._listed = set(self.previous) | set((read_manifest(real) or {}).get("files", ()))
        old = _swap(staging, real)
        self.staging = None  # from here on, the staging name may hold the earlier run: never discard it
        return old

    def _remove_old_run(self, old: Path) -> None:
        """Remove the files of the earlier run (only those its manifest listed), then its directory."""
        for name in (*sorted(self._listed), MANIFEST):
            target = old / name
            if target.is_symlink() or target.is_file():
                target.unlink()
            elif target.is_dir():
                shutil.rmtree(target)
        try:
            os.rmdir(old)
        except OSError:  # something appeared that the old run did not write: keep it, whole, beside
            self.moved_to = _replaced_name(self._real)
            os.rename(old, self.moved_to)


def _inspect(directory: Path, kind: str) -> str:
    """``"empty"``, ``"ours"`` (a run of ``kind`` and nothing else) or ``"other"``; may raise UnsafeManifestError."""
    entries = os.listdir(directory)
    if not entries:
        return "empty"
    manifest = read_manifest(directory)
    if manifest is None or manifest["kind"] != kind:
        return "other"
    listed = set(manifest["files"]) | {MANIFEST}
    return "ours" if set(entries) <= listed else "other"


def _shown(names: Sequence[str]) -> str:
    return ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")


def claim_output_dir(
    directory: Path, kind: str, files: Sequence[str] = (), *, overwrite: bool = False, option: str = "--out"
) -> OutputDir:
    """Check ``directory`` for a run of command ``kind`` before any work (see the module doc); changes nothing.

    Args:
        directory: the output directory.
        kind: the command's kind, recorded in the manifest.
        files: the file names the command may write there (for messages; a directory is recognised
            by its manifest alone).
        overwrite: accept a directory that is not one of this command's runs (it is moved aside
            when the new run is committed).
        option: the option naming the directory, for messages.

    Raises:
        ConfigError: for a file where the directory should be, an unwritable place, the working
            directory, or a directory that is not one of this command's runs (without ``overwrite``).
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ConfigError(f"argument {option}: expected a directory, got the file {str(directory)!r}")
    if directory.exists() and _holds_cwd(directory):
        raise ConfigError(
            f"argument {option}: expected a directory other than the working directory (or one holding it), got "
            f"{str(directory)!r}; a run is written beside it and swapped in: choose another {option}"
        )
    if not directory.exists():
        ensure_writable(directory, option)
        return OutputDir(directory, kind)
    parent = Path(os.path.realpath(directory)).parent
    try:  # the staging directory and the swap are made beside the directory
        ensure_writable(parent, option)
    except ConfigError as exc:
        reason = str(exc).rpartition("(")[2].rstrip(")")
        raise ConfigError(
            f"argument {option}: cannot replace the directory {directory}: its parent {parent} is not writable "
            f"({reason}); a run is written beside the directory and swapped in"
        ) from None
    entries = sorted(os.listdir(directory))
    if not entries:
        return OutputDir(directory, kind)
    ways_out = (
        f"choose another {option}, or pass --overwrite to move it aside to {directory.name}.replaced-<date-time> "
        "and write a fresh one"
    )
    try:
        manifest = read_manifest(directory)
    except UnsafeManifestError as exc:
        if overwrite:
            return OutputDir(directory, kind, foreign=True)
        raise ConfigError(
            f"argument {option}: {directory} has a manifest ({MANIFEST}) that lists {exc.entry!r}, which is not a "
            f"file name inside it (copied from elsewhere?); nothing was changed; {ways_out}"
        ) from None
    if manifest is not None and manifest["kind"] == kind:
        listed = set(manifest["files"])
        extra = [e for e in entries if e not in listed and e != MANIFEST]
        if not extra:
            return OutputDir(directory, kind, previous=tuple(sorted(listed & set(entries))))
        if overwrite:
            return OutputDir(directory, kind, foreign=True)
        raise ConfigError(
            f"argument {option}: {directory} holds an earlier {kind} run and files it did not write "
            f"({_shown(extra)}); move them out, or {ways_out}"
        )
    if overwrite:
        return OutputDir(directory, kind, foreign=True)
    if manifest is not None:
        what = f"holds the outputs of swarm-land {manifest['kind']}, not of {kind}"
    else:
        what = f"is not empty and was not written by swarm-land {kind} (it has no {MANIFEST}; it has {_shown(entries)})"
    raise ConfigError(f"argument {option}: {directory} {what}; {ways_out}")
