"""A result folder on disk: complete or absent.

A result folder is written by one writer at a time, in a hidden temporary sibling,
and put in place in one step:

- :class:`FolderLock`: an ``fcntl.flock`` on the sibling ``.NAME.lock``, held for
  the whole run; a second writer of the same folder is refused at once, with the
  holder's pid. Taking it removes the temporary siblings of dead writers.
- :func:`make_staging`: the temporary sibling ``.NAME.tmp-<pid>-<random>``.
- :func:`write_manifest`: the last file written, ``manifest.json``: versions, the
  command, the run's start and end time (ISO 8601, UTC), the status and every
  file's name, size [bytes] and SHA-256.
- :func:`replace_folder`: swaps the staging folder with the old one in one
  ``renameat2(RENAME_EXCHANGE)`` (Linux, glibc >= 2.28), then deletes the old;
  where that call is missing or the file system does not support it, it falls back to
  rename old aside, rename new in place, delete old -- and in that fallback the
  folder is briefly absent (never mixed). Never merges: no file of the old folder
  survives.
- :func:`check_replaceable`: refuses to replace a folder that is not a swmr result.
- :func:`verified_files`: checks a folder against its manifest (the reading side).

Test hook: the environment variable ``SWMR_TEST_SAVE_DELAY`` (seconds, float) makes
:func:`save_delay_hook` sleep between the files of a save, so that a test can kill a
process in the middle of it. It has no other use.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import hashlib
import io
import json
import os
import platform
import re
import secrets
import shutil
import stat
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

from swmr.errors import ResultFileError

MANIFEST = "manifest.json"
FORMAT = "swmr-result"
FORMAT_VERSION = 1
MANIFEST_MAX_BYTES = 4 << 20
"""A manifest larger than this [bytes] is refused unread (ours are ~2 kB)."""
CHUNK = 1 << 20
"""Read and write chunk [bytes]: hashing and copying stay memory-bounded."""

LEGACY_NAMES = frozenset({
    "timeseries.csv", "timeseries.parquet", "state.npz", "robot.json", "summary.json", "scenario.toml",
    "base_motion.png", "wheel_forces.png", "arms.png", "interaction_wrench.png", "terrain.png",
})
"""The files of a result folder written before manifests existed (such a folder may be replaced)."""

_STALE = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-(?P<pid>\d+)-[0-9a-f]+$")


def utc_now() -> str:
    """The time now, ISO 8601 in UTC with a ``Z``, to the microsecond."""
    return datetime.now(timezone.utc).isoformat(timespec="microseconds").replace("+00:00", "Z")


def versions() -> dict[str, str]:
    """Versions of swmr, Pinocchio, numpy and Python."""
    from importlib.metadata import PackageNotFoundError, version

    import numpy
    import pinocchio

    try:
        swmr_version = version("swmr")
    except PackageNotFoundError:  # a source tree that was never installed
        swmr_version = "unknown"
    return {"swmr": swmr_version, "pinocchio": pinocchio.__version__, "numpy": numpy.__version__,
            "python": platform.python_version()}


def save_delay_hook() -> None:
    """Sleep ``SWMR_TEST_SAVE_DELAY`` seconds if set (a test hook, see the module docstring)."""
    delay = os.environ.get("SWMR_TEST_SAVE_DELAY")
    if delay:
        time.sleep(float(delay))


# --- the lock -------------------------------------------------------------------------------------


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def make_parents(directory: Path) -> None:
    """Create the parent folders of ``directory``; a file in the way is an ``ENOTDIR`` OSError naming it."""
    for ancestor in (directory.parent, *directory.parent.parents):
        if os.path.lexists(ancestor):
            if not ancestor.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, f"Not a directory: {ancestor} is a file", str(ancestor))
            break
    directory.parent.mkdir(parents=True, exist_ok=True)


def folder_path(directory: str | Path) -> Path:
    """``directory`` as an absolute path whose parent is resolved (``..``, symlinks), so that the
    lock and the temporary siblings are made beside the folder, never inside it.

    The last component is kept as given (a symlink there is refused by
    :func:`check_replaceable`, not followed); a path that names no component of its own
    (``.``, ``..``, ``a/..``) is resolved whole.

    Raises:
        ResultFileError: For the root folder (it has no parent to write beside).
    """
    p = Path(directory)
    p = p.resolve() if p.name in ("", ".", "..") else p.parent.resolve() / p.name
    if not p.name:
        raise ResultFileError(p, "is the root folder; a result folder must be a folder inside another")
    return p


PID_WAIT = 1.0
"""[s] How long a run refused by a :class:`FolderLock` waits for the holder's pid to appear in the
lock file (the holder writes it just after taking the lock) before it names the holder "unknown"."""


class FolderLock:
    """Exclusive right to write the result folder ``directory``, until :meth:`release`.

    The lock is an ``fcntl.flock`` on the sibling ``.NAME.lock`` (which holds the
    holder's pid); the kernel drops it when the holder dies, however it dies. The lock
    file is removed on release.

    Raises:
        ResultFileError: If another process holds it (naming its pid), at once.
        OSError: If the lock file cannot be created (e.g. the parent is read-only).
    """

    def __init__(self, directory: str | Path):
        self.directory = folder_path(directory)
        self.path = self.directory.parent / f".{self.directory.name}.lock"
        make_parents(self.directory)
        deadline = time.monotonic() + PID_WAIT
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
                os.close(fd)
                if not holder and time.monotonic() < deadline:  # locked, its pid not written yet
                    time.sleep(0.005)
                    continue
                raise ResultFileError(
                    self.directory,
                    f"another swmr run is writing this folder (pid {holder or 'unknown'}, lock {self.path}); "
                    "wait for it to finish or choose another --out") from None
            try:  # the file we locked must still be the one at the path (a releaser unlinks it)
                same = os.stat(self.path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self.fd: int | None = fd
        remove_stale_siblings(self.directory)

    def release(self) -> None:
        """Give the lock up (idempotent)."""
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        os.close(self.fd)  # closing drops the flock
        self.fd = None

    def __enter__(self) -> "FolderLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def remove_stale_siblings(directory: Path) -> list[Path]:
    """Delete the temporary siblings of ``directory`` left by writers that died; returns them.

    Call with the folder's lock held.
    """
    removed = []
    try:
        entries = list(os.scandir(directory.parent))
    except OSError:
        return removed
    for entry in entries:
        m = _STALE.match(entry.name)
        if m is None or m["name"] != directory.name or _pid_alive(int(m["pid"])):
            continue
        path = Path(entry.path)
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        removed.append(path)
    return removed


# --- writing --------------------------------------------------------------------------------------


def check_replaceable(directory: str | Path) -> None:
    """Refuse to write ``directory`` if it exists and is not a swmr result folder.

    A folder may be replaced if it does not exist, is empty, holds a ``manifest.json``
    that :func:`read_manifest` accepts as a swmr manifest (a web app's ``manifest.json``
    does not make a folder a result), or holds only the files of a result folder of an
    older swmr (:data:`LEGACY_NAMES`).

    Raises:
        ResultFileError: Naming the folder and why (a file, a symlink, or a folder of other files).
    """
    d = Path(directory)
    try:
        st = os.lstat(d)
    except FileNotFoundError:
        return
    except NotADirectoryError:  # a parent is a file: the write fails, and is rescued
        return
    if stat.S_ISLNK(st.st_mode):
        raise ResultFileError(d, "is a symbolic link; give the real folder as --out (a link is not replaced)")
    if not stat.S_ISDIR(st.st_mode):
        raise ResultFileError(d, "exists and is not a folder; refusing to replace it")
    names = os.listdir(d)
    if not names:
        return
    shown = ", ".join(sorted(names)[:5]) + (", ..." if len(names) > 5 else "")
    if MANIFEST in names:
        try:
            read_manifest(d)
            return
        except ResultFileError as err:
            why = f"its {MANIFEST} is not a swmr result manifest: {err.reason}"
    else:
        legacy = all(n in LEGACY_NAMES and (d / n).is_file() and not (d / n).is_symlink() for n in names)
        if legacy and ("summary.json" in names or "state.npz" in names):
            return
        why = f"no {MANIFEST}"
    raise ResultFileError(
        d, f"exists and is not a swmr result folder ({why}; it holds {shown}); refusing to replace "
        "it, which would delete what it holds: choose another --out, or remove it yourself")


def make_staging(directory: Path) -> Path:
    """Create the hidden temporary sibling that :func:`replace_folder` later puts in place."""
    make_parents(directory)
    staging = directory.parent / f".{directory.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    staging.mkdir(mode=0o755)
    return staging


def write_atomically(path: str | os.PathLike, write) -> Path:
    """Write ``path`` complete or not at all: ``write(fh)`` fills a temporary binary file beside it,
    which is flushed, synced and renamed over ``path`` (a full disk or a kill never leaves half a
    file), mode 0644; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), 0o644)  # mkstemp's 0600 would make the file private
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomically(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` complete or not at all (:func:`write_atomically`)."""
    return write_atomically(path, lambda fh: fh.write(text.encode("utf-8")))


def fsync_path(path: Path) -> None:
    """Flush a file or folder to disk."""
    fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sha256_file(fh) -> tuple[int, str]:
    """Size [bytes] and SHA-256 (hex) of an open binary file, read in chunks from its start."""
    h, size = hashlib.sha256(), 0
    fh.seek(0)
    while chunk := fh.read(CHUNK):
        h.update(chunk)
        size += len(chunk)
    return size, h.hexdigest()


def write_manifest(staging: Path, *, status: str, command, start_time, end_time, extra: dict | None = None) -> dict:
    """Hash every file of ``staging``, write ``manifest.json`` last, fsync files and folder.

    Args:
        staging: The folder, complete but for its manifest.
        status: The run's status, e.g. ``ok``, ``interrupted``.
        command: The command line (list of str) or the API call (str).
        start_time, end_time: The run's start and end, ISO 8601 UTC (or None if unknown).
        extra: More top-level entries.

    Returns:
        The manifest written.
    """
    files = []
    for name in sorted(os.listdir(staging)):
        path = staging / name
        if name == MANIFEST or not path.is_file() or path.is_symlink():
            raise ResultFileError(path, "is not a regular file; a result folder holds regular files only")
        with open(path, "rb") as fh:
            size, digest = sha256_file(fh)
            os.fsync(fh.fileno())
        files.append({"name": name, "size": size, "sha256": digest})
    manifest = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "status": status,
        "command": command, "start_time": start_time, "end_time": end_time, "written": utc_now(),
        "versions": versions(), **(extra or {}), "files": files,
    }
    path = staging / MANIFEST
    with open(path, "wb") as fh:
        fh.write(manifest_bytes(manifest))
        fh.flush()
        os.fsync(fh.fileno())
    fsync_path(staging)
    return manifest


SELF_HASH = "manifest_sha256"
_ZEROS = "0" * 64


def manifest_bytes(manifest: dict) -> bytes:
    """The manifest as written: indented JSON whose last key, ``manifest_sha256``, is the SHA-256 of
    these very bytes with that value written as 64 zeros. Any change to the file, even in
    whitespace, is then seen (an accident, not a forgery: anyone can recompute it)."""
    body = {k: v for k, v in manifest.items() if k != SELF_HASH}
    text = json.dumps({**body, SELF_HASH: _ZEROS}, indent=2) + "\n"
    digest = hashlib.sha256(text.encode()).hexdigest()
    head, _, tail = text.rpartition(f'"{SELF_HASH}": "{_ZEROS}"')
    return (head + f'"{SELF_HASH}": "{digest}"' + tail).encode()


def _self_hash_ok(raw: bytes, digest: str) -> bool:
    head, sep, tail = raw.rpartition(f'"{SELF_HASH}": "{digest}"'.encode())
    return bool(sep) and hashlib.sha256(head + f'"{SELF_HASH}": "{_ZEROS}"'.encode() + tail).hexdigest() == digest


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def exchange(a: Path, b: Path) -> bool:
    """Swap paths ``a`` and ``b`` atomically (Linux ``renameat2``); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):  # not glibc >= 2.28
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def replace_folder(staging: Path, directory: Path) -> None:
    """Put the complete folder ``staging`` at ``directory``, replacing (never merging) an old one.

    With the old folder present: one atomic swap where the system has it (see the module
    docstring), else rename old aside + rename new + delete old, during which the folder
    is briefly absent. The parent folder is fsynced.
    """
    check_replaceable(directory)
    if os.path.lexists(directory):
        save_delay_hook()
        if exchange(staging, directory):
            old = staging  # the swap put the old folder there
        else:
            old = directory.parent / f".{directory.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
            os.rename(directory, old)
            try:
                os.rename(staging, directory)
            except OSError:
                os.rename(old, directory)  # put the old folder back
                raise
        # the new folder is in place: what is left to do cannot undo that (a stale `old` is
        # removed by the next writer that takes the lock)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(staging, directory)
    try:
        fsync_path(directory.parent)
    except OSError:
        pass


# --- reading --------------------------------------------------------------------------------------


def open_regular(path: Path):
    """Open ``path`` for binary reading, refusing a symlink or anything but a regular file."""
    try:  # O_NONBLOCK: a FIFO in place of a file must not block the open
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK)
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise ResultFileError(path, "is a symbolic link; links inside a result folder are refused") from None
        raise ResultFileError(path, f"cannot be read: {err.strerror}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise ResultFileError(path, "is not a regular file")
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_manifest(directory: Path) -> dict:
    """The manifest of ``directory``, checked for its shape (not yet against the files)."""
    path = directory / MANIFEST
    if not os.path.lexists(path):
        raise ResultFileError(
            path, "is missing: not a complete swmr result (an interrupted write, or written by an older swmr); "
            "run the simulation again")
    with open_regular(path) as fh:
        raw = fh.read(MANIFEST_MAX_BYTES + 1)
    if len(raw) > MANIFEST_MAX_BYTES:
        raise ResultFileError(path, f"is larger than {MANIFEST_MAX_BYTES} bytes; not a swmr manifest")
    try:
        m = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:  # RecursionError: nested too deep
        raise ResultFileError(path, f"is not valid JSON ({err})") from None
    if not isinstance(m, dict) or m.get("format") != FORMAT:
        raise ResultFileError(path, f"is not a swmr result manifest (its \"format\" must be {FORMAT!r})")
    digest = m.get(SELF_HASH)
    if not (isinstance(digest, str) and re.fullmatch(r"[0-9a-f]{64}", digest) and _self_hash_ok(raw, digest)):
        raise ResultFileError(path, f"its {SELF_HASH} does not match its content (the manifest was altered)")
    if m.get("format_version") != FORMAT_VERSION:
        raise ResultFileError(path, f"format_version = {m.get('format_version')!r}; this swmr reads {FORMAT_VERSION}")
    if not isinstance(m.get("status"), str):
        raise ResultFileError(path, "\"status\" must be a string")
    files = m.get("files")
    if not isinstance(files, list):
        raise ResultFileError(path, "\"files\" must be a list")
    seen = set()
    for i, f in enumerate(files):
        ok = (isinstance(f, dict) and set(f) == {"name", "size", "sha256"} and isinstance(f["name"], str)
              and type(f["size"]) is int and f["size"] >= 0 and isinstance(f["sha256"], str)
              and re.fullmatch(r"[0-9a-f]{64}", f["sha256"]) is not None)
        if not ok:
            raise ResultFileError(path, f"files[{i}] must be {{\"name\": str, \"size\": int >= 0, \"sha256\": 64 hex}}")
        name = f["name"]
        if name in ("", ".", "..", MANIFEST) or "/" in name or "\\" in name or "\0" in name:
            raise ResultFileError(path, f"files[{i}].name = {name!r} is not a file name of a result folder")
        if name in seen:
            raise ResultFileError(path, f"files[{i}].name = {name!r} is listed twice")
        seen.add(name)
    return m


def verified_files(directory: str | Path) -> dict:
    """Check ``directory`` against its manifest; returns the manifest.

    Refuses: a missing or malformed manifest; a symlink or non-regular entry; a file present but
    not listed; a listed file missing, or whose size or SHA-256 differs.

    A reader must then parse each file from :func:`verified_bytes`, not from a second open of its
    path: the folder may have been replaced meanwhile.

    Raises:
        ResultFileError: Naming the file and the reason.
    """
    d = Path(directory)
    if not d.is_dir():
        raise ResultFileError(d, "is not a folder" if d.exists() else "does not exist")
    m = read_manifest(d)
    listed = {f["name"]: f for f in m["files"]}
    for entry in os.scandir(d):
        if entry.is_symlink():
            raise ResultFileError(Path(entry.path), "is a symbolic link; links inside a result folder are refused")
        if not entry.is_file(follow_symlinks=False):
            raise ResultFileError(Path(entry.path), "is not a regular file; a result folder holds regular files only")
        if entry.name == MANIFEST:
            continue
        if entry.name not in listed:
            raise ResultFileError(Path(entry.path), f"is not listed in {MANIFEST}: the folder is not one result")
    for name, f in listed.items():
        path = d / name
        if not os.path.lexists(path):
            raise ResultFileError(path, f"is listed in {MANIFEST} but missing")
        with open_regular(path) as fh:
            _check_entry(path, f, *sha256_file(fh))
    return m


def verified_bytes(directory: str | Path, manifest: dict, name: str, bound: int | None = None) -> bytes:
    """The bytes of the file ``name`` of ``directory``, read once and checked against ``manifest``
    (from :func:`verified_files`): the bytes returned are the bytes whose size and SHA-256 matched,
    whatever happens to the folder meanwhile. One file is held at a time.

    Args:
        bound: Refuse, unread, a file the manifest says is larger [bytes] (None: no bound but its size).

    Raises:
        ResultFileError: Naming the file: not listed, larger than ``bound``, or not as listed.
    """
    path = Path(directory) / name
    f = next((f for f in manifest["files"] if f["name"] == name), None)
    if f is None:
        raise ResultFileError(path, f"is not listed in {MANIFEST}")
    if bound is not None and f["size"] > bound:
        raise ResultFileError(path, f"is larger than {bound} bytes ({MANIFEST} says {f['size']}); refused unread")
    with open_regular(path) as fh:
        data = fh.read(f["size"] + 1)  # one byte more than listed: a longer file is seen
        size = len(data) if len(data) <= f["size"] else os.fstat(fh.fileno()).st_size
    _check_entry(path, f, size, hashlib.sha256(data).hexdigest())
    return data


class VerifiedStream(io.RawIOBase):
    """The file ``name`` of ``directory`` read once, front to back, hashed as it is read: for a
    parser that reads sequentially (a CSV), so that the file need not be held in memory.

    Not seekable. After parsing call :meth:`verify`: it reads what the parser left, and refuses
    (ResultFileError) unless the bytes the parser was given are, in size and SHA-256, the file
    ``manifest`` lists -- so a parse of other data is never returned.
    """

    def __init__(self, directory: str | Path, manifest: dict, name: str):
        super().__init__()
        self.path = Path(directory) / name
        self.entry = next((f for f in manifest["files"] if f["name"] == name), None)
        if self.entry is None:
            raise ResultFileError(self.path, f"is not listed in {MANIFEST}")
        self._fh = open_regular(self.path)
        self._hash, self._size = hashlib.sha256(), 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        n = self._fh.readinto(buffer)
        self._hash.update(memoryview(buffer)[:n])
        self._size += n
        if self._size > self.entry["size"]:
            _check_entry(self.path, self.entry, os.fstat(self._fh.fileno()).st_size, "")
        return n

    def verify(self) -> None:
        """Hash the rest of the file and check it against the manifest; closes the stream."""
        while chunk := self._fh.read(CHUNK):
            self._hash.update(chunk)
            self._size += len(chunk)
        self.close()
        _check_entry(self.path, self.entry, self._size, self._hash.hexdigest())

    def close(self) -> None:
        self._fh.close()
        super().close()


def _check_entry(path: Path, f: dict, size: int, digest: str) -> None:
    if size != f["size"]:
        raise ResultFileError(path, f"has {size} bytes, {MANIFEST} says {f['size']} (truncated or altered)")
    if digest != f["sha256"]:
        raise ResultFileError(path, f"SHA-256 differs from {MANIFEST} (altered after it was written)")
