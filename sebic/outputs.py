"""Command outputs that are complete or absent.

A file is written under a temporary name in its own folder (``NAME.tmp-<pid>.SUFFIX``), flushed,
fsynced and renamed over the old one (:func:`atomic_write`, :func:`atomic_path`), so a reader sees
the old file or the new one, never a part. A command that writes a folder of files stages them
all in ``OUT/.staging-<pid>/`` (:class:`OutputFolder`); :meth:`OutputFolder.commit` moves them into
``OUT``, removes the files the previous run of the command listed but this one did not write, and
writes the manifest ``OUT/.sebic-outputs.json`` (command, options, files) last. A run that fails
or is interrupted before the commit leaves the previous output as it was.

This module stands alone: it imports no other sebic package.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterator, Mapping
from datetime import UTC, datetime
from pathlib import Path

#: The manifest of an output folder: which command wrote it, with which options, and its files.
MANIFEST = ".sebic-outputs.json"
#: Prefix of the staging folders inside an output folder (``.staging-<pid>``).
STAGING = ".staging-"


class OutputError(ValueError):
    """An output path that cannot be used; the message names the option, the path and the reason."""


def _tmp_name(path: Path) -> Path:
    """``NAME.tmp-<pid>.SUFFIX`` beside ``path`` (the suffix kept for savers that dispatch on it)."""
    return path.with_name(f"{path.stem}.tmp-{os.getpid()}{path.suffix}")


def _fsync(path: Path) -> None:
    with path.open("rb+") as fh:
        os.fsync(fh.fileno())


def atomic_write(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` through a temporary file and a rename; returns ``path``."""
    path = Path(path)
    with atomic_path(path) as tmp, tmp.open("wb") as fh:
        fh.write(data.encode() if isinstance(data, str) else data)
        fh.flush()
        os.fsync(fh.fileno())
    return path


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for a saver (``fig.savefig``, ``np.savez``, ...); on a
    normal exit it is fsynced and renamed to ``path``, on an exception removed (``path`` untouched)."""
    path = Path(path)
    tmp = _tmp_name(path)
    try:
        yield tmp
        if not tmp.is_file():
            raise OSError(f"{path}: the saver wrote nothing")
        _fsync(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_file(path: str | Path, option: str, *, create_parents: bool = True) -> Path:
    """Check that ``path`` can be written as a file (not a folder; its folder exists or can be
    created and is writable); :class:`OutputError` naming ``option`` otherwise. Writes nothing."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a directory, not a file")
    folder = path.parent
    if not create_parents and not folder.is_dir():
        raise OutputError(f"{option} {path}: the folder {folder} does not exist")
    _check_creatable(folder, option, path)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{option} {path}: is not writable")
    return path


def check_folder(path: str | Path, option: str) -> Path:
    """Check that ``path`` is a folder or can be created as one, and is writable; writes nothing."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {path}: exists and is not a directory")
    _check_creatable(path, option, path)
    return path


def _check_creatable(folder: Path, option: str, shown: Path) -> None:
    base = _nearest_existing(folder)
    if not base.is_dir():
        raise OutputError(f"{option} {shown}: cannot be created: {base} is a file, not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {shown}: {base} is not writable")


def read_manifest(folder: str | Path) -> dict | None:
    """The manifest of ``folder`` (``command``, ``options``, ``files``), None if there is none;
    :class:`OutputError` if it is unreadable."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or not isinstance(data.get("command"), str):
            raise ValueError("not a sebic output manifest")
        files = data.get("files", [])
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise ValueError("its 'files' is not a list of names")
    except (OSError, ValueError) as exc:
        raise OutputError(f"{path}: unreadable manifest ({exc}); remove it or use --overwrite") from None
    return data


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutputFolder:
    """The output folder ``out`` of ``command``, checked now and written only by :meth:`commit`.

    Refused (:class:`OutputError`, nothing written) when ``out`` is not a usable folder, or holds the
    outputs of another command or files sebic did not write, unless ``overwrite``: then the files
    the old manifest lists are cleared at the commit, foreign files are left (or replaced where
    this run writes the same name). ``owned``: top-level names inside ``out`` the command manages
    itself (not staged, never removed, not foreign, e.g. the report's ``training`` run).
    Use as a context manager: whatever was staged and not committed is removed on exit.
    """

    def __init__(
        self,
        out: str | Path,
        command: str,
        *,
        overwrite: bool = False,
        options: Mapping[str, object] | None = None,
        owned: tuple[str, ...] = (),
        option: str = "--out",
    ) -> None:
        self.out = check_folder(out, option)
        self.command = command
        self.options = {k: str(v) for k, v in (options or {}).items()}
        self.owned = owned
        self._stage: Path | None = None
        self._stage_name = self.out / f"{STAGING}{os.getpid()}"
        self._created = not self.out.exists()
        try:
            self._old = read_manifest(self.out)
        except OutputError:
            if not overwrite:
                raise
            self._old = None
        old_files = set(self._old["files"]) if self._old else set()
        if self._old and self._old["command"] != command and not overwrite:
            raise OutputError(
                f"{option} {self.out}: holds the outputs of `sebic {self._old['command']}`; "
                "use another folder or --overwrite (which replaces them)"
            )
        foreign = [f for f in self._files() if f not in old_files]
        if foreign and not overwrite:
            raise OutputError(
                f"{option} {self.out}: holds files sebic did not write here (e.g. {foreign[0]}); "
                "use another folder or --overwrite (which leaves them)"
            )

    def _files(self) -> list[str]:
        """Files under ``out`` (relative, sorted) but the manifest, staging folders and owned names."""
        if not self.out.is_dir():
            return []
        skip = {MANIFEST, *self.owned}
        found = []
        for p in self.out.rglob("*"):
            rel = p.relative_to(self.out)
            if rel.parts[0] in skip or rel.parts[0].startswith(STAGING) or p.is_dir():
                continue
            found.append(rel.as_posix())
        return sorted(found)

    @property
    def stage(self) -> Path:
        """The staging folder (created on first use; stale ones of dead processes removed then)."""
        if self._stage is None:
            self.out.mkdir(parents=True, exist_ok=True)
            for old in self.out.glob(f"{STAGING}*"):
                pid = old.name[len(STAGING) :]
                if old.is_dir() and (not pid.isdigit() or not _pid_alive(int(pid))):
                    shutil.rmtree(old, ignore_errors=True)
            self._stage = self._stage_name
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage.mkdir()
        return self._stage

    def final(self, staged: str | Path) -> Path:
        """Where a staged path lands in ``out`` after the commit."""
        return self.out / Path(staged).relative_to(self._stage_name)

    def commit(self) -> list[Path]:
        """Move the staged files into ``out``, remove the old run's files not written again, write
        the manifest; returns the final paths (sorted)."""
        stage = self.stage
        written = sorted(p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_file())
        for rel in written:
            src, dst = stage / rel, self.out / rel
            _fsync(src)
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
        for rel in sorted(set(self._old["files"] if self._old else ()) - set(written)):
            stale = self.out / rel
            if stale.is_file() and not stale.is_symlink():
                stale.unlink()
            for parent in stale.parents:  # prune folders the removal emptied, up to out
                if parent == self.out or not parent.is_dir() or any(parent.iterdir()):
                    break
                parent.rmdir()
        manifest = {
            "command": self.command,
            "options": self.options,
            "files": written,
            "written": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        atomic_write(self.out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
        shutil.rmtree(stage, ignore_errors=True)
        self._stage = None
        return [self.out / rel for rel in written]

    def discard(self) -> None:
        """Remove what was staged (and ``out`` itself if this run created it and it is empty)."""
        if self._stage is not None:
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None
        if self._created and self.out.is_dir() and not any(self.out.iterdir()):
            self.out.rmdir()

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.discard()
