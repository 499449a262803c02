"""Shared by the method tests: generated scenes (cached) and their scores."""

import functools

from stereomatch import match, metrics
from stereomatch.datasets import synthetic
from stereomatch.preprocess import to_gray


@functools.cache
def scene(name, w=120, h=90, ndisp=24):
    """(left, right, gt, nonocc, ndisp) of a generated scene, gray float64."""
    s = synthetic.render_scene(name, width=w, height=h, ndisp=ndisp)
    return to_gray(s.left), to_gray(s.right), s.disp, s.nonocc, ndisp


def scores(name, method, cost, **kw):
    """The map of ``method`` on scene ``name`` and its metrics."""
    left, right, gt, nonocc, ndisp = scene(name)
    d = match(left, right, method=method, cost=cost, ndisp=ndisp, **kw)
    return d, metrics.evaluate(d, gt, nonocc)


def plugin_site(root, package: str, entry_points: str, modules: dict[str, str]):
    """What ``pip install`` of a plugin would leave in ``root``: a dist-info with METADATA and
    ``entry_points`` (the text of entry_points.txt), and the ``modules`` (name -> source).
    Returns ``root``, for ``sys.path``."""
    info = root / f"{package.replace('-', '_')}-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {package}\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(entry_points)
    for name, source in modules.items():
        (root / f"{name}.py").write_text(source)
    return root


def zip_bytes(entries) -> bytes:
    """A zip archive of ``(name, bytes)`` entries, in memory."""
    import io as _io
    import zipfile

    buf = _io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in entries:
            zf.writestr(name, data)
    return buf.getvalue()
