"""The on-disk scene layout every source installs, its loading, and its safe installation.

A scene folder holds

* ``im0.png``, ``im1.png`` — left and right 8-bit views (gray or RGB);
* ``disp0.pfm`` — left ground truth, float32, ``inf`` unknown;
* ``calib.txt`` — Middlebury calibration (at least cam0, cam1, doffs, baseline, width,
  height, ndisp);
* ``mask0nocc.png`` — 255 non-occluded, 128 occluded, 0 unknown, where it is known;
* ``.stereomatch-scene`` — the marker that says this tool installed the folder, so that a
  later fetch may replace it. A folder without the marker is never deleted or overwritten.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import io

__all__ = [
    "FILES",
    "MARKER",
    "load_scene",
    "occlusion_mask",
    "check_destination",
    "install",
    "staging_folder",
    "clean_stale",
    "check_scene_name",
    "check_scorable",
    "MIN_KNOWN",
    "SCENE_NAME",
    "STAGING_MARKER",
]

#: The files of the layout, in the order a scene lists them (mask optional).
FILES = ("im0.png", "im1.png", "disp0.pfm", "calib.txt", "mask0nocc.png")
MARKER = ".stereomatch-scene"
#: Written into a staging folder the moment it is made: only folders carrying it (or an old
#: scene's :data:`MARKER`) are ever removed as stale.
STAGING_MARKER = ".stereomatch-staging"
#: What a scene name may be: a single path component that is not hidden (so never ``.`` or
#: ``..``, never a staging folder's name) and never leaves its dataset's folder.
SCENE_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")


#: The fewest pixels of known ground truth a scene may have (and at least :data:`MIN_KNOWN_SHARE`
#: of its pixels): below that a correlation or a bad-δ percentage says nothing about a method.
MIN_KNOWN = 100
MIN_KNOWN_SHARE = 0.01


def check_scorable(gt: np.ndarray, where) -> None:
    """Refuse ground truth that cannot score a map (``ValueError`` naming ``where``): fewer known
    pixels than :data:`MIN_KNOWN` or :data:`MIN_KNOWN_SHARE` of the image, or one value on
    every known pixel (a correlation with it is undefined)."""
    known = gt[np.isfinite(gt)]
    need = max(MIN_KNOWN, int(np.ceil(MIN_KNOWN_SHARE * gt.size)))
    if known.size < need:
        raise ValueError(
            f"{where}: ground truth has {known.size} known pixels, fewer than the {need} a score needs "
            f"(at least {MIN_KNOWN} and {MIN_KNOWN_SHARE:.0%} of the image)"
        )
    if known.min() == known.max():
        raise ValueError(
            f"{where}: ground truth is {known.min():g} on every known pixel; no map can be scored against it"
        )


def check_scene_name(name: str, where: str = "scene") -> str:
    """``name`` if it is a safe scene folder name (:data:`SCENE_NAME`), else ``ValueError``."""
    if not isinstance(name, str) or not SCENE_NAME.match(name):
        raise ValueError(
            f"{where} {name!r}: not a scene name (letters, digits, '_', '.', '-', not starting with '.'; "
            f"a scene is one folder inside its dataset's folder)"
        )
    return name


def occlusion_mask(disp0: np.ndarray, disp1: np.ndarray, tol: float = 1.0) -> np.ndarray:
    """A Middlebury-style ``mask0nocc`` from left and right ground truth by a cross check.

    A left pixel with known disparity d is non-occluded (255) when the right ground truth at
    ``x - d`` (nearest pixel) is known and within ``tol`` of d, occluded (128) otherwise;
    unknown left disparity gives 0.

    Returns
    -------
    (H, W) ndarray of uint8
    """
    h, w = disp0.shape
    known = np.isfinite(disp0)
    xs = np.arange(w)[None, :] - np.where(known, disp0, 0)
    xr = np.rint(xs).astype(np.int64)
    inside = known & (xr >= 0) & (xr < w)
    rows = np.broadcast_to(np.arange(h)[:, None], (h, w))
    d1 = np.full((h, w), np.inf, dtype=np.float64)
    d1[inside] = disp1[rows[inside], xr[inside]]
    ok = inside & np.isfinite(d1) & (np.abs(d1 - np.where(known, disp0, 0)) <= tol)
    return np.where(known, np.where(ok, 255, 128), 0).astype(np.uint8)


def load_scene(folder: str | os.PathLike) -> dict:
    """Read a scene folder once, checking the layout.

    Returns
    -------
    dict
        (MiddEval3's ``disp0GT.pfm`` is read where there is no ``disp0.pfm``.)
        ``left``, ``right``: (H, W, 3) uint8 RGB (a gray view is repeated to three channels);
        ``gt``: (H, W) float32 disparity, pixels, ``inf`` unknown, checked to be physical
        (:func:`stereomatch.io.read_ground_truth`); ``nonocc``: (H, W) bool or None;
        ``calib``: :class:`stereomatch.io.Calib`.

    Raises
    ------
    ValueError
        A missing or unreadable file, sizes that differ, or ground truth outside [0, W]; the
        message names the file.
    """
    folder = Path(folder)
    gt_name = (
        "disp0.pfm" if (folder / "disp0.pfm").is_file() or not (folder / "disp0GT.pfm").is_file() else "disp0GT.pfm"
    )
    for name in ("im0.png", "im1.png", gt_name, "calib.txt"):
        if not (folder / name).is_file():
            raise ValueError(f"{folder / name}: missing from the scene folder")
    left, right = io.read_pair(folder / "im0.png", folder / "im1.png")
    gt = io.read_ground_truth(folder / gt_name)
    check_scorable(gt, folder / gt_name)
    if gt.shape != left.shape[:2]:
        raise ValueError(f"{folder / 'disp0.pfm'}: size {gt.shape[::-1]} differs from im0.png {left.shape[1::-1]}")
    calib = io.read_calib(folder / "calib.txt")
    nonocc = None
    if (folder / "mask0nocc.png").exists():
        nonocc = io.read_nonocc(folder / "mask0nocc.png")
        if nonocc.shape != gt.shape:
            raise ValueError(f"{folder / 'mask0nocc.png'}: size differs from disp0.pfm")
    return {"left": left, "right": right, "gt": gt, "nonocc": nonocc, "calib": calib}


def check_destination(dest: Path) -> None:
    """Refuse a destination that this tool did not install (nothing is touched).

    Allowed: a path that does not exist, an empty folder, or a scene folder carrying
    :data:`MARKER`. Anything else (a file, a folder with the user's data, a folder of scene
    folders) raises ``ValueError`` naming it.
    """
    if not dest.exists() and not dest.is_symlink():
        return
    if dest.is_symlink() or not dest.is_dir():
        raise ValueError(f"{dest}: exists and is not a folder; refusing to replace it")
    if (dest / MARKER).is_file() or not any(dest.iterdir()):
        return
    raise ValueError(
        f"{dest}: a non-empty folder that stereomatch did not install; refusing to "
        f"replace it (choose another --dest, or remove it yourself)"
    )


def _stale_pattern(name: str) -> re.Pattern:
    # tempfile.mkdtemp names: prefix + 8 characters of [a-z0-9_]
    return re.compile(rf"^\.{re.escape(name)}\.(old\.)?[a-z0-9_]{{8}}$")


def staging_folder(dest: Path, pid: int | None = None) -> Path:
    """A fresh hidden sibling of ``dest`` to assemble a scene in, marked :data:`STAGING_MARKER`
    with its owner (``pid``, default this process, and the host), so that only a dead owner's
    folder is ever taken for stale."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    owner = json.dumps({"pid": os.getpid() if pid is None else int(pid), "host": socket.gethostname()})
    (tmp / STAGING_MARKER).write_text(owner)
    return tmp


#: A staging folder whose owner cannot be told (an older marker, another host) is stale only
#: after this many seconds without a change.
STALE_AFTER = 24 * 3600


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def _ours(p: Path) -> bool:
    """Whether the hidden sibling ``p`` is a folder this tool made *and* left behind: a staging
    folder carries :data:`STAGING_MARKER` (written first) naming its owner, which must be gone;
    an old scene moved aside carries :data:`MARKER`."""
    if ".old." in p.name:
        return (p / MARKER).is_file()
    marker = p / STAGING_MARKER
    try:
        owner = json.loads(marker.read_text())
        pid, host = int(owner["pid"]), str(owner["host"])
    except (OSError, ValueError, KeyError, TypeError):
        if not marker.is_file():
            return False
        pid, host = None, None
    if host == socket.gethostname() and pid is not None:
        return not _alive(pid)
    try:  # an owner this host cannot ask: stale once nothing changed for a day
        return time.time() - marker.stat().st_mtime > STALE_AFTER
    except OSError:
        return False


def clean_stale(dest: Path) -> None:
    """Remove staging folders of ``dest`` left by a killed earlier fetch (SIGKILL, power loss).

    Only folders with the staging name pattern *and* the marker this tool wrote, whose owning
    process is gone, are removed (a concurrent fetch's live folder is not stale); an empty one
    (killed between ``mkdtemp`` and the marker) is removed with ``rmdir``, which cannot lose
    anything, once it has stayed empty for :data:`STALE_EMPTY_AFTER` (a concurrent fetch's is
    empty for an instant). A user's folder of the same name is never touched.
    """
    pattern = _stale_pattern(dest.name)
    for p in dest.parent.iterdir():
        if not (pattern.match(p.name) and p.is_dir() and not p.is_symlink()):
            continue
        if _ours(p):
            shutil.rmtree(p, ignore_errors=True)
        elif not any(True for _ in p.iterdir()) and _idle(p, STALE_EMPTY_AFTER):
            try:
                p.rmdir()  # only if empty
            except OSError:
                pass


#: An empty staging folder is a concurrent fetch between ``mkdtemp`` and its marker until it
#: has stayed empty this long (s); only then is it a killed one's.
STALE_EMPTY_AFTER = 60.0


def _idle(p: Path, seconds: float) -> bool:
    try:
        return time.time() - p.stat().st_mtime > seconds
    except OSError:
        return False


def install(tmp: Path, dest: Path, origin: dict) -> Path:
    """Check the assembled scene in ``tmp``, mark it, and move it to ``dest`` atomically.

    An existing ``dest`` (checked by :func:`check_destination`) is moved aside, replaced and
    only then deleted, so at every moment ``dest`` is either the old scene or the new one.
    """
    load_scene(tmp)
    (tmp / STAGING_MARKER).unlink(missing_ok=True)
    own = sorted(f.name for f in tmp.iterdir())
    with io.atomic_write(tmp / MARKER, "w") as fh:
        json.dump(dict(origin, files=own), fh, sort_keys=True)
    os.chmod(tmp, io.default_mode(directory=True))
    for f in tmp.iterdir():
        os.chmod(f, io.default_mode())
    check_destination(dest)  # again: it may have changed while we downloaded
    _keep_users_files(dest, tmp, own)
    for _ in range(8):  # a concurrent install of the same scene may put dest back between two moves
        old = None
        try:
            if dest.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.old.", dir=dest.parent))
                os.replace(dest, old)  # an empty folder or a marked scene (checked above)
            os.replace(tmp, dest)
            return dest
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOENT) or not tmp.is_dir():
                raise
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    raise OSError(errno.EBUSY, f"{dest}: other fetches keep replacing it; try again")


def _keep_users_files(dest: Path, tmp: Path, new_files: list[str]) -> None:
    """Carry into the new scene ``tmp`` every entry of the old scene ``dest`` that is not the
    old scene's own (a user's notes, results), so a refetch deletes nothing of theirs. The old
    marker lists the files it installed; a marker from before the list counts the layout's
    files as its own."""
    if not (dest / MARKER).is_file():
        return
    try:
        installed = set(json.loads((dest / MARKER).read_text()).get("files") or ())
    except (OSError, ValueError, AttributeError):
        installed = set()
    installed |= set(FILES) | {MARKER}
    for entry in dest.iterdir():
        if entry.name in installed:
            continue
        if entry.name in new_files:
            raise ValueError(f"{entry}: not a file of the installed scene, and the new scene has a file of that "
                             "name; move it away and fetch again")  # fmt: skip
        target = tmp / entry.name
        if entry.is_dir() and not entry.is_symlink():
            shutil.copytree(entry, target, symlinks=True)
        else:
            shutil.copy2(entry, target, follow_symlinks=False)
