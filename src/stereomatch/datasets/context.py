"""What every source's fetch gets: the options, the download cache, and verified downloads."""

from __future__ import annotations

import dataclasses
import shutil
from importlib import resources as _resources
from pathlib import Path

from .download import download, load_checksums, record_checksum, sha256_of, verify_content

__all__ = ["FetchOptions", "FetchContext", "default_checksums_path", "find_member"]


@dataclasses.dataclass
class FetchOptions:
    """Options of :func:`stereomatch.datasets.fetch` that only some datasets use.

    Attributes
    ----------
    variant : {'perfect', 'imperfect'}
        Middlebury 2014 calibration variant.
    view : {'', 'E', 'L'}
        Middlebury 2014 right view: ``im1`` (default), ``im1E`` (exposure change) or ``im1L``
        (lighting change), written as ``im1.png``.
    resolution : {'Q', 'H', 'F'}
        MiddEval3 size.
    size : {'FullSize', 'HalfSize', 'ThirdSize'}
        Middlebury 2005/2006 size.
    illumination, exposure : int
        Middlebury 2005/2006 lighting (1-3) and exposure (0-2) of the views.
    gt_divisor : float, optional
        ``local`` folders of view1/view5 (or im2/im6) with a disp1.png (disp2.png) ground truth:
        what its values are divided by (the size factor: 2005/2006 FullSize 1, HalfSize 2,
        ThirdSize 3; 2003 quarter size 4).
    base_url : str, optional
        Mirror of the dataset (for ``local``: the folder holding the scene folders).
    sha256 : str, optional
        Expected digest of the (single) archive or file this fetch downloads.
    checksums : path, optional
        Checksum list to verify against (default: the package's list).
    record : path, optional
        Checksum list to which the digests of this fetch's downloads are added once the scene
        has installed (a download that was then rejected is never recorded).
    cache : path, optional
        Where downloaded archives are kept (default: ``<dest>/../.downloads``).
    seed, width, height, ndisp : int
        Synthetic scene parameters.
    retries : int
        Download retries.
    backoff : float
        First retry delay, seconds (doubling).
    timeout : float
        Socket timeout and stall deadline of a download, seconds.
    progress : bool, optional
        Progress bar (default: when stderr is a terminal).
    """

    variant: str = "perfect"
    view: str = ""
    resolution: str = "Q"
    size: str = "ThirdSize"
    illumination: int = 1
    exposure: int = 1
    gt_divisor: float | None = None
    base_url: str | None = None
    sha256: str | None = None
    checksums: str | None = None
    record: str | None = None
    cache: str | None = None
    seed: int = 0
    width: int = 240
    height: int = 180
    ndisp: int = 32
    retries: int = 4
    backoff: float = 1.0
    timeout: float = 60.0
    progress: bool | None = None

    def __post_init__(self) -> None:
        import math

        div = self.gt_divisor
        if div is not None and (isinstance(div, bool) or not isinstance(div, (int, float)) or not math.isfinite(div)
                                or not 0 < div <= MAX_GT_DIVISOR):  # fmt: skip
            raise ValueError(f"gt_divisor={div!r}: must be a number in (0, {MAX_GT_DIVISOR}] (the size factor of an "
                             "integer-scaled ground truth: 2005/2006 ThirdSize 3, 2003 quarter size 4)")  # fmt: skip


#: Largest ``gt_divisor``: Tsukuba's x16 PNG is the largest factor a Middlebury set uses.
MAX_GT_DIVISOR = 64


def default_checksums_path() -> Path:
    """The checksum list shipped with the package (starts empty: Middlebury publishes none)."""
    return Path(str(_resources.files("stereomatch") / "data" / "checksums.txt"))


def find_member(root: Path, name: str, archive: Path) -> Path:
    """The first file called ``name`` under ``root``, extracted from ``archive`` (for messages)."""
    hits = sorted(p for p in root.rglob(name) if p.is_file())
    if not hits:
        raise ValueError(f"{archive}: archive has no {name}")
    return hits[0]


@dataclasses.dataclass
class FetchContext:
    """One fetch in progress: its options, its cache folder, and the digests to record."""

    opts: FetchOptions
    cache: Path
    digests: dict[str, str] = dataclasses.field(default_factory=dict)
    #: Local path (a cached download, an unpacked scratch folder) -> the URL it came from, so an
    #: error about a file that is then removed names the download instead.
    sources: dict[str, str] = dataclasses.field(default_factory=dict)

    def explain(self, message: str) -> str:
        """``message`` with every path of this fetch that no longer exists replaced by its URL."""
        removed = False
        for path, url in sorted(self.sources.items(), key=lambda kv: -len(kv[0])):
            if path in message and not Path(path).exists():
                message, removed = message.replace(path, url), True
        return message + (" (the download is removed from the cache)" if removed else "")

    def _expected(self, url: str, single: bool) -> str | None:
        if self.opts.sha256 and single:
            return self.opts.sha256.lower()
        return load_checksums(self.opts.checksums or default_checksums_path()).get(url)

    def get(self, url: str, dest: Path, single: bool = True) -> Path:
        """Download one file to ``dest``, reusing a cached copy only if it verifies.

        ``single`` says the fetch downloads just this file, so ``opts.sha256`` applies to it.
        A cached file that fails its check (content or digest) is deleted and downloaded again.
        """
        expected = self._expected(url, single)
        self.sources[str(dest)] = url
        if dest.exists():
            try:
                verify_content(dest)
                if expected is not None and sha256_of(dest) != expected:
                    raise ValueError("sha256 mismatch")
                self._note(url, dest)
                return dest
            except ValueError:
                dest.unlink()
        download(
            url,
            dest,
            sha256=expected,
            retries=self.opts.retries,
            backoff=self.opts.backoff,
            timeout=self.opts.timeout,
            progress=self.opts.progress,
        )
        self._note(url, dest)
        return dest

    def _note(self, url: str, dest: Path) -> None:
        # digests are computed only when they will be recorded
        self.digests[url] = sha256_of(dest) if self.opts.record else ""

    def forget(self, *paths: Path) -> None:
        """Delete cached downloads that turned out unusable, so no later fetch reuses them."""
        for p in paths:
            p.unlink(missing_ok=True)

    def record(self) -> None:
        """Add this fetch's digests to ``opts.record`` (call once the scene has installed)."""
        if self.opts.record:
            for url, digest in self.digests.items():
                record_checksum(self.opts.record, url, digest)

    def unpack(self, archive: Path, label: str, names: tuple[str, ...], where=lambda n: True):
        """Extract only the members called ``names`` (that satisfy ``where``) to a scratch folder.

        Returns the scratch folder; the caller removes it (``shutil.rmtree``).
        """
        from .download import safe_extract

        scratch = self.cache / f".{label}.unpacked"
        shutil.rmtree(scratch, ignore_errors=True)
        url = self.sources.get(str(archive))
        if url:
            self.sources[str(scratch)] = f"{url}!"  # a member of the archive: <url>!<member>
        wanted = set(names)
        safe_extract(archive, scratch, members=lambda n: Path(n).name in wanted and where(n))
        return scratch
