"""Manifest files of :mod:`slipoc.transaction`: hashing, reading, durable writes.

Kept apart from the transaction's logic; the public names are re-exported by
:mod:`slipoc.transaction`.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from .errors import ManifestError

#: The manifest of a run folder (a sweep folder names its own: ``manifest.json``).
MANIFEST = ".slipoc-manifest.json"


def sha256_file(path: str | os.PathLike) -> str:
    """The hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def code_fingerprint() -> str:
    """Hash of slipoc's own source: resumable work must not mix results of two codes."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def read_manifest(folder: str | os.PathLike, name: str = MANIFEST) -> dict | None:
    """The manifest ``folder/name`` as a dict, None if absent.

    Raises :class:`~slipoc.errors.ManifestError` if it is unreadable or not a
    JSON object (a truncated file, another program's file of that name).
    """
    path = Path(folder) / name
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ManifestError(folder, f"{path} is not a readable slipoc manifest ({e})") from None
    if not isinstance(doc, dict):
        raise ManifestError(folder, f"{path} is not a slipoc manifest (not a JSON object)")
    files = doc.get("files", {})
    if not isinstance(files, dict):
        raise ManifestError(folder, f"{path} is not a slipoc manifest ('files' is not a table)")
    # Every entry is read as a table (size, sha256, the caller's details): check the shape
    # here, once, so that no reader meets a number or a list where a table belongs.
    bad = sorted(str(n) for n, e in files.items() if not isinstance(e, dict))
    if bad:
        raise ManifestError(
            folder, f"{path} is not a slipoc manifest (the entry of {bad[0]} is not a table)"
        )
    return doc


def _fsync_path(path: Path, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if directory:  # some systems cannot open a folder; its entries are then best effort
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def _atomic_json(path: Path, doc: dict, tmp_dir: Path) -> None:
    tmp = tmp_dir / f".{path.name}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, sort_keys=True)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_journal(path: Path) -> dict[str, dict]:
    """Entries committed one by one since the manifest; a torn last line is ignored.

    A ``put`` line records a file that landed (size, sha256, the caller's
    details); an ``intent`` line names a file about to land, known but not
    trusted (``{"pending": True}``).
    """
    out: dict[str, dict] = {}
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return out
    for line in lines:
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if not isinstance(rec, dict) or not isinstance(rec.get("name"), str):
            continue
        name = rec.pop("name")
        if rec.pop("op", "") == "put":
            out[name] = rec
        else:
            out.setdefault(name, {"pending": True})
    return out
