"""Output folders that are never lost or left half-written: one transaction for every writer.

``slipoc solve``, ``slipoc simulate``, ``slipoc codegen --out`` and the sweeps'
checkpoint folders all write through :class:`OutputTransaction`
(docs/problem-files.md, "Output folders"):

* **Ownership.** A folder belongs to the run recorded in its manifest
  (:data:`MANIFEST`, a JSON file written last): its :class:`Owner` (the
  command and the problem file, by path and by hash) and every file with its
  size and sha256. A folder that holds another owner's results, or files the
  manifest does not list (files slipoc did not write), is refused with
  :class:`~slipoc.errors.OutputConflictError` before anything is touched,
  unless ``force=True`` (``--force``). An empty path is always refused. A
  re-run of the same owner replaces its own files.
* **Writability** is checked by :meth:`OutputTransaction.open`, before the
  caller starts its work: a probe file is written and removed.
* **Staging.** Files are written into the hidden ``DIR/.slipoc-partial/staged/``
  (:meth:`~OutputTransaction.path`, :meth:`~OutputTransaction.write_bytes`).
  :meth:`~OutputTransaction.commit` fsyncs each, records a *pending*
  manifest that names them, moves them into place one by one with
  :func:`os.replace`, removes the files of the earlier run of the same owner
  that this run did not write, and writes the final manifest last: the commit
  point. A process killed at any moment leaves the earlier run complete, the
  new one complete, or (killed during the moves) a folder whose manifest says
  ``"complete": false`` and names every file in it, which the same run
  repairs; the next :meth:`~OutputTransaction.open` clears the staging.
* **Incremental commits** (:meth:`~OutputTransaction.commit_file`) serve
  resumable work such as sweep chunks: each file is moved into place and then
  recorded, with the caller's details (a chunk's case range), in an
  append-only journal beside the manifest, folded into the manifest by the
  final :meth:`~OutputTransaction.commit`. :meth:`~OutputTransaction.read`
  returns a recorded file only if its size and sha256 still match.
* **Checkpoints** of long studies live in ``DIR/.slipoc-partial/checkpoints/``
  (:meth:`~OutputTransaction.checkpoints`): kept when a run is interrupted so
  that the same command resumes, discarded when the problem or slipoc's code
  changed, removed by the final commit.

:meth:`~OutputTransaction.abort` (also on leaving a ``with`` block without a
commit) removes the staged files and whatever the transaction created, so an
error leaves the folder as it was (except resumable checkpoints and committed
journal entries, which are kept on purpose).
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

from ._manifest import (
    MANIFEST,
    _atomic_json,
    _fsync_path,
    code_fingerprint,
    read_journal,
    read_manifest,
    sha256_file,
)
from ._version import __version__
from .errors import (
    InvalidParameterError,
    ManifestError,
    OutputConflictError,
    OutputFolderError,
)

try:  # POSIX: two slipoc processes never write one folder at the same time
    import fcntl
except ImportError:  # pragma: no cover - Windows: no lock
    fcntl = None  # type: ignore[assignment]

#: The hidden subfolder of staged files, the journal and checkpoints.
PARTIAL = ".slipoc-partial"
#: ``manifest["format"]``.
MANIFEST_FORMAT = "slipoc-manifest/1"
_RESERVED = {"format", "slipoc_version", "owner", "complete", "written_at", "files"}


def check_folder(name: str, value: Any) -> Path:
    """``value`` as an output folder path: a non-empty ``str`` or ``os.PathLike``.

    Raises :class:`~slipoc.errors.InvalidParameterError` for another type (a
    number, None, bytes) and :class:`~slipoc.errors.OutputFolderError` for an
    empty or blank path, before anything is touched.
    """
    if not isinstance(value, (str, os.PathLike)):
        raise InvalidParameterError(name, value, "a folder path (str or os.PathLike)")
    text = os.fspath(value)
    if not isinstance(text, str):  # a PathLike of bytes
        raise InvalidParameterError(name, value, "a folder path (str or os.PathLike of str)")
    if not text.strip():
        raise OutputFolderError(
            text, "the output folder is an empty path: name a folder (--out DIR)"
        )
    return Path(text)


@dataclass(frozen=True)
class Owner:
    """Whose results a folder holds: the run that may replace them.

    ``command`` is ``"solve"``, ``"simulate"``, ``"codegen"``, ``"sweep"``...;
    ``key`` identifies the input (the problem file's resolved path, a library
    name, a sweep fingerprint); ``sha256`` the input's content hash, if any.
    Two owners are the same when their commands agree and either their keys
    or their (non-empty) hashes do, so an edited problem file still owns its
    folder, and so does a moved one.
    """

    command: str
    key: str
    sha256: str = ""

    @classmethod
    def of_problem_file(cls, command: str, path: str | os.PathLike) -> Owner:
        """The owner for ``command`` run on the problem file at ``path``."""
        try:
            digest = sha256_file(path)
        except OSError:
            digest = ""
        return cls(command, str(Path(path).resolve()), digest)

    def same_as(self, other: Owner) -> bool:
        return self.command == other.command and (
            self.key == other.key or bool(self.sha256 and self.sha256 == other.sha256)
        )

    def as_dict(self) -> dict:
        return {"command": self.command, "key": self.key, "sha256": self.sha256}

    @classmethod
    def from_dict(cls, d: Any) -> Owner | None:
        if not isinstance(d, Mapping):
            return None
        return cls(str(d.get("command", "")), str(d.get("key", "")), str(d.get("sha256", "")))

    def describe(self) -> str:
        return f"slipoc {self.command} of {self.key}"


class OutputTransaction:
    """Write a run's files into ``folder`` all-or-nothing (the module docstring).

    Parameters
    ----------
    folder : path
        The output folder (created by :meth:`open` if needed).
    owner : Owner
        Who the files belong to.
    force : bool
        Write even into a folder that holds another owner's results or files
        slipoc did not write (those are left alone; another owner's files
        this run does not rewrite are removed as stale).
    manifest : str
        The manifest's file name.
    meta : mapping, optional
        Extra top-level manifest entries (a sweep's fingerprint, its size).
    force_hint : str
        How the refusal message tells the user to force (``"--force"``).

    Use it as ``with OutputTransaction(dir, owner) as tx: ...; tx.commit()``:
    leaving the block without a commit aborts.
    """

    def __init__(
        self,
        folder: str | os.PathLike,
        owner: Owner,
        *,
        force: bool = False,
        manifest: str = MANIFEST,
        meta: Mapping[str, Any] | None = None,
        force_hint: str = "--force",
    ) -> None:
        self.folder = check_folder("folder", folder)
        text = str(self.folder)
        self.owner = owner
        self.force = bool(force)
        self.manifest_name = manifest
        self.meta = dict(meta or {})
        if _RESERVED & set(self.meta):
            raise ValueError(f"meta may not set {sorted(_RESERVED & set(self.meta))}")
        self.force_hint = force_hint
        self._dir = Path(os.path.abspath(text))
        self._partial = self._dir / PARTIAL
        self._staged_dir = self._partial / "staged"
        self._journal = self._partial / "journal.jsonl"
        self._info: dict[str, dict] = {}
        self._kept: set[str] = set()
        self._old: dict | None = None
        self._old_files: dict[str, dict] = {}  # the listing: manifest + journal
        self._created: list[Path] = []
        self._stale_journal = False  # see _check_ownership
        self._lock_fd: int | None = None
        self._state = "new"
        self._manifest_written = False

    # -- opening --------------------------------------------------------------------------
    @property
    def staging(self) -> Path:
        """The folder where this run's files are written before the commit."""
        return self._staged_dir

    @property
    def files(self) -> dict[str, dict]:
        """The files the folder's manifest (and journal) record: name to size, sha256, ..."""
        return {k: dict(v) for k, v in self._old_files.items() if not v.get("pending")}

    def __enter__(self) -> OutputTransaction:
        if self._state == "new":
            self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> Literal[False]:
        if self._state == "open":
            self.abort()
        return False

    def open(self) -> OutputTransaction:
        """Refuse a folder this run may not write, check it is writable, set up staging.

        Any OSError (a name longer than the file system allows, a permission) is an
        :class:`~slipoc.errors.OutputFolderError`, and the folders this call created
        are removed again: a refused folder is left as it was.
        """
        if self._state != "new":
            raise RuntimeError("the transaction was already opened")
        d = self._dir
        try:
            if d.exists() and not d.is_dir():
                raise OutputFolderError(self.folder, f"{self.folder} exists and is not a folder")
            if d.is_dir():
                self._check_ownership()
            self._make_dirs(d)
            self._lock()
        except (OSError, OutputFolderError) as e:
            self._remove_created()  # another process's lock: touch none of its files
            if isinstance(e, OutputFolderError):
                raise
            raise self._os_error("cannot write to the output folder", e) from None
        try:
            shutil.rmtree(self._staged_dir, ignore_errors=True)  # a killed run's leftovers
            self._make_dirs(self._staged_dir)
            for probe in (self._staged_dir / ".probe", d / f".slipoc-probe-{os.getpid()}"):
                with open(probe, "wb") as fh:
                    fh.write(b"slipoc")
                    fh.flush()
                    os.fsync(fh.fileno())
                probe.unlink()
        except OSError as e:
            self._state = "open"
            self.abort()
            raise self._os_error("cannot write to the output folder", e) from None
        self._state = "open"
        return self

    def _os_error(self, what: str, e: OSError) -> OutputFolderError:
        return OutputFolderError(self.folder, f"{what} {self.folder}: {e.strerror or e}")

    def _check_ownership(self) -> None:
        try:
            old = read_manifest(self._dir, self.manifest_name)
        except ManifestError:
            if not self.force:
                raise
            old = None
        files = dict(old.get("files", {})) if old else {}
        owner = Owner.from_dict(old.get("owner")) if old else None
        adopt = old is not None and owner is not None and owner.same_as(self.owner)
        if adopt and self._journal.exists():
            files.update(read_journal(self._journal))
        # A journal beside no manifest of this owner (the manifest deleted, or another
        # run's) records chunks of an unknown run: never read, and replaced by this run's
        # at its first commit_file (not now: a refused or failed run changes nothing).
        self._stale_journal = not adopt
        names = set(os.listdir(self._dir)) - {self.manifest_name, PARTIAL}
        foreign = sorted(n for n in names if n not in files)
        other = old is not None and (owner is None or not owner.same_as(self.owner))
        if (foreign or other) and not self.force:
            if other:
                what = owner.describe() if owner else "an unknown run"
                msg = (
                    f"{self.folder} holds the results of another run ({what}); choose "
                    f"another folder, or pass {self.force_hint} to replace them"
                )
            else:
                shown = ", ".join(foreign[:5]) + (
                    f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
                )
                msg = (
                    f"{self.folder} holds files slipoc did not write ({shown}); choose "
                    f"another folder, or pass {self.force_hint} to write into it anyway "
                    f"(files of the names this run writes are replaced, the others left "
                    f"alone)"
                )
            raise OutputConflictError(
                self.folder, msg, foreign, owner.describe() if other and owner else ""
            )
        if other:  # forced over another run: its files are stale, nothing of it is trusted
            files = {k: {**v, "pending": True} for k, v in files.items()}
        self._old, self._old_files = old, files

    def _make_dirs(self, d: Path) -> None:
        missing = []
        p = d
        while not p.exists():
            missing.append(p)
            p = p.parent
        for m in reversed(missing):  # one by one: each recorded as soon as it exists
            try:
                m.mkdir()
            except FileExistsError:  # made by someone else meanwhile: not ours to remove
                continue
            self._created.append(m)

    def _lock(self) -> None:
        if fcntl is None or self._lock_fd is not None:
            return
        self._make_dirs(self._partial)
        fd = os.open(self._partial / "lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise OutputFolderError(
                self.folder,
                f"{self.folder} is being written by another slipoc process; wait for it to finish",
            ) from None
        self._lock_fd = fd

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def _require_open(self) -> None:
        if self._state != "open":
            raise RuntimeError(f"the transaction is {self._state}, not open")

    # -- writing --------------------------------------------------------------------------
    @staticmethod
    def _check_name(name: str) -> None:
        if (
            not name
            or name in (".", "..")
            or "/" in name
            or os.sep in name
            or name.startswith(".slipoc")
            or name == MANIFEST
        ):
            raise ValueError(f"{name!r} is not a plain file name this transaction can write")

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` (a plain name; committed if it exists then)."""
        self._require_open()
        self._check_name(name)
        return self._staged_dir / name

    def write_bytes(self, name: str, data: bytes, **info: Any) -> Path:
        """Stage ``data`` as the file ``name``; ``info`` goes into its manifest entry."""
        p = self.path(name)
        try:
            with open(p, "wb") as fh:
                fh.write(data)
        except OSError as e:
            raise OutputFolderError(
                self.folder, f"cannot write {name} to {self.folder}: {e.strerror or e}"
            ) from None
        if info:
            self._info[name] = dict(info)
        return p

    def write_text(self, name: str, text: str, **info: Any) -> Path:
        """Stage ``text`` (UTF-8) as the file ``name``."""
        return self.write_bytes(name, text.encode("utf-8"), **info)

    def keep(self, name: str) -> None:
        """Keep the recorded file ``name`` as part of this run (resumed work)."""
        self._require_open()
        if name not in self.files:
            raise KeyError(f"{name} is not recorded in {self.folder}'s manifest")
        self._kept.add(name)

    def read(self, name: str) -> bytes:
        """A recorded file's bytes; :class:`ManifestError` if its size or sha256 differ."""
        entry = self.files.get(name)
        if entry is None:
            raise ManifestError(self.folder, f"{name} is not recorded in the manifest")
        path = self._dir / name
        try:
            data = path.read_bytes()
        except OSError as e:
            raise ManifestError(
                self.folder, f"{path} is missing or unreadable ({e.strerror or e})"
            ) from None
        if len(data) != entry.get("size"):
            raise ManifestError(
                self.folder,
                f"{path} has {len(data)} bytes where its manifest records {entry.get('size')}",
            )
        if hashlib.sha256(data).hexdigest() != entry.get("sha256"):
            raise ManifestError(
                self.folder,
                f"{path} does not match the checksum its manifest records (changed or replaced)",
            )
        return data

    def _entry(self, name: str) -> dict:
        p = self._staged_dir / name
        _fsync_path(p)
        return {"size": p.stat().st_size, "sha256": sha256_file(p), **self._info.get(name, {})}

    def _manifest(self, files: Mapping[str, dict], complete: bool) -> dict:
        return {
            "format": MANIFEST_FORMAT,
            "slipoc_version": __version__,
            "owner": self.owner.as_dict(),
            "complete": complete,
            "written_at": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            **self.meta,
            "files": dict(sorted(files.items())),
        }

    def _write_manifest(self, files: Mapping[str, dict], complete: bool) -> None:
        _atomic_json(self._dir / self.manifest_name, self._manifest(files, complete), self._partial)
        self._manifest_written = True

    def _check_destinations(self, names: list[str]) -> None:
        """Refuse, before anything moves, a name the folder holds as a folder of its own.

        ``os.replace`` cannot put a file over a folder; found only while moving, the
        files moved before it would stay behind, recorded nowhere.
        """
        taken = [n for n in names if (self._dir / n).is_dir() and not (self._dir / n).is_symlink()]
        if taken:
            raise OutputConflictError(
                self.folder,
                f"{self.folder} holds a folder named {taken[0]}, a file this run writes; "
                f"move or rename it (even {self.force_hint} does not replace a folder)",
                taken,
            )

    def commit_file(self, name: str, data: bytes, **info: Any) -> None:
        """Write ``name`` and move it into place now, recorded in the journal with ``info``."""
        self._require_open()
        self._check_name(name)
        self._check_destinations([name])
        try:
            if not self._manifest_written:
                # Claim the folder (fresh, or forced from another owner) and mark it
                # incomplete until the final commit folds the journal in.
                self._write_manifest(self._old_files, complete=False)
            if self._stale_journal:
                self._journal.unlink(missing_ok=True)
                self._stale_journal = False
            self.write_bytes(name, data)
            entry = {
                "name": name,
                "op": "put",
                "size": len(data),
                "sha256": hashlib.sha256(data).hexdigest(),
                **info,
            }
            _fsync_path(self._staged_dir / name)
            with open(self._journal, "a", encoding="utf-8") as fh:
                # The intent names the file before it lands, so a kill in between
                # leaves a file the folder's records know (untrusted), not a foreign one.
                fh.write(json.dumps({"name": name, "op": "intent"}) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                os.replace(self._staged_dir / name, self._dir / name)
                fh.write(json.dumps(entry) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as e:
            raise OutputFolderError(
                self.folder, f"cannot write {name} to {self.folder}: {e.strerror or e}"
            ) from None
        self._info.pop(name, None)
        self._old_files[name] = {k: v for k, v in entry.items() if k not in ("name", "op")}
        self._kept.add(name)

    def commit(self) -> list[str]:
        """Move every staged file into place, remove stale files, write the manifest last.

        Returns the names of the files this call moved into place.
        """
        self._require_open()
        try:
            staged = sorted(
                p.name
                for p in self._staged_dir.iterdir()
                if p.is_file() and not p.name.startswith(".slipoc") and p.name != ".probe"
            )
            self._check_destinations(staged)
            new = {n: self._entry(n) for n in staged}
            keep = {
                n: self._old_files[n]
                for n in self._kept
                if n in self._old_files and not self._old_files[n].get("pending")
            }
            files = {**keep, **new}
            if staged:  # names the incoming files before they land (see commit_file)
                self._write_manifest(
                    {**self._old_files, **{n: {"pending": True} for n in staged}}, False
                )
            for n in staged:
                os.replace(self._staged_dir / n, self._dir / n)
            for n in sorted(set(self._old_files) - set(files)):
                stale = self._dir / n
                if stale.is_file() or stale.is_symlink():
                    stale.unlink()
            self._write_manifest(files, complete=True)
            _fsync_path(self._dir, directory=True)
        except OSError as e:
            raise OutputFolderError(
                self.folder, f"cannot commit the results to {self.folder}: {e.strerror or e}"
            ) from None
        self._unlock()
        shutil.rmtree(self._partial, ignore_errors=True)
        self._old_files, self._state = files, "committed"
        return staged

    # -- checkpoints and abort ------------------------------------------------------------
    def checkpoints(self, key: str = "") -> Path:
        """The folder for resumable work of this owner; emptied if ``key`` or the code changed.

        ``key`` should change whenever the checkpoints would no longer be valid
        (the problem's content, a reduced-settings flag).
        """
        self._require_open()
        root = self._partial / "checkpoints"
        state_file = self._partial / "state.json"
        state = {"owner": self.owner.as_dict(), "key": key, "code": code_fingerprint()}
        try:
            old = json.loads(state_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = None
        if old != state:
            shutil.rmtree(root, ignore_errors=True)
            _atomic_json(state_file, state, self._partial)
        root.mkdir(exist_ok=True)
        return root

    @property
    def has_checkpoints(self) -> bool:
        """Whether resumable work is kept in the checkpoint folder."""
        root = self._partial / "checkpoints"
        return root.is_dir() and any(p.is_file() for p in root.rglob("*"))

    def abort(self) -> None:
        """Undo this run: staged files and whatever it created go; resumable work stays."""
        if self._state != "open":
            return
        shutil.rmtree(self._staged_dir, ignore_errors=True)
        keep_partial = self.has_checkpoints or self._journal.exists()
        self._unlock()
        if not keep_partial:
            shutil.rmtree(self._partial, ignore_errors=True)
            manifest = self._dir / self.manifest_name
            if self._manifest_written and self._old is None:
                manifest.unlink(missing_ok=True)
        self._remove_created()
        self._state = "aborted"

    def _remove_created(self) -> None:
        for d in reversed(self._created):
            try:
                d.rmdir()  # only if empty: never anything this run did not create
            except OSError:
                pass

    def close(self) -> None:
        """End an incremental run without the final commit (its journal is kept)."""
        self.abort()


__all__ = [
    "check_folder",
    "OutputTransaction",
    "Owner",
    "read_manifest",
    "sha256_file",
    "code_fingerprint",
    "MANIFEST",
    "PARTIAL",
    "MANIFEST_FORMAT",
]
