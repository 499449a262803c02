"""What a user takes away beside the map: validity, the right map, a confidence, depth, a point
cloud and a picture — each against a hand computation on a generated pair."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from helpers import scene

from stereomatch import cli, depth, io, match, match_result
from stereomatch.io import Calib


def _calib(w=80, h=40, f=100.0, baseline=200.0, doffs=5.0, ndisp=16):
    cam = np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1]], float)
    return Calib(cam, cam.copy(), doffs, baseline, w, h, ndisp)


def test_match_result_is_match_with_validity_right_map_and_confidence():
    left, right, gt, nonocc, ndisp = scene("occlusion")
    kw = dict(method="sgm", cost="census", ndisp=ndisp)
    r = match_result(left, right, confidence=True, **kw)
    np.testing.assert_array_equal(r.disparity, match(left, right, **kw))  # the same map, bit for bit
    assert r.validity.dtype == np.uint8 and set(np.unique(r.validity)) <= {0, 1, 2, 3, 4, 5, 6}
    occ = np.isfinite(gt) & ~nonocc
    assert np.mean(r.validity[occ] == 4) > 0.6  # the scene's occlusions: filled after being occluded
    assert np.mean(r.validity[nonocc] == 0) > 0.9
    assert r.right is not None and r.right.shape == r.disparity.shape
    assert r.confidence.min() >= 0 and r.confidence.max() <= 1
    assert r.confidence[r.validity == 0].mean() > 2 * r.confidence[r.validity == 4].mean()
    plain = match_result(left, right, method="bm", cost="sad", ndisp=ndisp)
    assert plain.right is None and plain.confidence is None and (plain.validity == 0).all()


def test_left_right_agreement_by_hand():
    d = np.full((3, 12), 2.0, np.float32)
    dr = np.full((3, 12), 2.0, np.float32)
    dr[1, 5] = 3.5  # left x = 7 matches right x = 5: disagreement 1.5
    from stereomatch.confidence import lr_agreement

    c = lr_agreement(d, dr)
    assert c[0, 7] == 1.0 and c[1, 7] == pytest.approx(np.exp(-1.5)) and (c[:, :2] == 0).all()  # x - d < 0


def test_depth_follows_middleburys_formula_at_any_scale():
    calib = _calib()
    d = np.full((40, 80), 15.0, np.float32)
    d[0, 0] = np.nan
    z = depth.depth_from_disparity(d, calib)
    assert z[5, 5] == pytest.approx(200.0 * 100.0 / (15.0 + 5.0)) and np.isnan(z[0, 0])
    half = depth.depth_from_disparity(d[::2, ::2] / 2, calib, scale=0.5)  # the same scene at half size
    assert half[3, 3] == pytest.approx(z[6, 6])
    assert np.isnan(depth.depth_from_disparity(np.full((2, 2), -6.0), calib)).all()  # d + doffs <= 0


def test_point_cloud_and_ply_round_trip(tmp_path):
    calib = _calib()
    d = np.full((40, 80), 15.0, np.float32)
    d[:, :10] = np.nan
    colour = np.zeros((40, 80, 3), np.uint8)
    colour[..., 0] = 200
    pts, cols = depth.point_cloud(d, calib, colour)
    assert pts.shape == (40 * 70, 3) and cols.shape == pts.shape and (cols[:, 0] == 200).all()
    z = 200.0 * 100.0 / 20.0
    assert np.allclose(pts[:, 2], z)
    first = pts[0]  # pixel (y 0, x 10): X = (10 - 40) Z / f, Y = (0 - 20) Z / f
    assert first[0] == pytest.approx((10 - 40) * z / 100) and first[1] == pytest.approx((0 - 20) * z / 100)
    depth.write_ply(tmp_path / "c.ply", pts, cols)
    raw = (tmp_path / "c.ply").read_bytes()
    head, body = raw.split(b"end_header\n", 1)
    assert b"element vertex 2800" in head and b"property uchar red" in head
    rec = np.frombuffer(body, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"), ("b", "u1")])
    np.testing.assert_array_equal(rec["z"], pts[:, 2]) and np.testing.assert_array_equal(rec["r"], cols[:, 0])


def test_colorize_is_one_fixed_map_with_a_bar():
    d = np.tile(np.linspace(0, 15, 64, dtype=np.float32), (20, 1))
    d[0, 0] = np.nan
    img = depth.colorize(d, 0, 15)
    assert img.shape[0] == 20 + 30 and img.shape[1] == 64 and img.dtype == np.uint8
    assert (img[0, 0] == 0).all()
    lo = cv2.cvtColor(cv2.applyColorMap(np.array([[0]], np.uint8), cv2.COLORMAP_TURBO), cv2.COLOR_BGR2RGB)[0, 0]
    np.testing.assert_array_equal(img[5, 0], lo)
    with pytest.raises(ValueError, match="hi > lo"):
        depth.colorize(d, 3, 3)


def test_match_cli_writes_every_output(tmp_path, capsys):
    rng = np.random.default_rng(0)
    right = rng.integers(0, 256, (40, 80)).astype(np.uint8)
    left = np.roll(right, 4, axis=1)
    io.write_png(tmp_path / "im0.png", left)
    io.write_png(tmp_path / "im1.png", right)
    (tmp_path / "calib.txt").write_text("cam0=[100 0 40; 0 100 20; 0 0 1]\ncam1=[100 0 40; 0 100 20; 0 0 1]\n"
                                        "doffs=5\nbaseline=200\nwidth=80\nheight=40\nndisp=8\n")  # fmt: skip
    out = {k: tmp_path / f"o.{k}" for k in ("pfm", "validity", "right", "conf", "png", "depth", "ply")}
    rc = cli.main(["match", str(tmp_path / "im0.png"), str(tmp_path / "im1.png"), "--method", "bm", "--cost", "sad",
                   "--set", "window=5", "--set", "refine=lr_check,fill", "-o", str(out["pfm"]),
                   "--validity", str(out["validity"]), "--right-map", str(out["right"]), "--confidence",
                   str(out["conf"]), "--png", str(out["png"]), "--depth", str(out["depth"]),
                   "--ply", str(out["ply"])])  # fmt: skip
    assert rc == 0, capsys.readouterr().err
    d = io.read_pfm(out["pfm"])
    assert np.median(d[:, 10:]) == 4
    v = cv2.imread(str(out["validity"]), cv2.IMREAD_UNCHANGED)
    assert v.shape == (40, 80) and (v[:, :4] == 4).all()  # no right pixel sees x < 4: filled occlusions
    assert io.read_pfm(out["depth"])[20, 40] == pytest.approx(200 * 100 / (4 + 5))
    assert io.read_pfm(out["right"]).shape == (40, 80) and out["png"].stat().st_size > 0
    assert out["ply"].read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
    rc = cli.main(["match", str(tmp_path / "im0.png"), str(tmp_path / "im1.png"), "--method", "bm", "--cost", "sad",
                   "--right-map", str(tmp_path / "r2.pfm"), "-o", str(tmp_path / "x.pfm")])  # fmt: skip
    assert rc == 2 and "no right map is computed" in capsys.readouterr().err


@pytest.mark.parametrize(
    "method, cost",
    [("bm", "sad"), ("bmdp", "sad"), ("bp", "sad"), ("gf", "sad"), ("hog", "sad"), ("dwac", "sad"),
     ("sgm", "census"), ("mgm", "census"), ("crossbased", "census"), ("opencv_sgbm", "native")],
)  # fmt: skip
def test_negative_disparities_through_disparity_range(method, cost):
    """A pair whose every disparity is -3 (the right view shifted the other way, as a verged rig
    gives): matched with disparity_range=(-6, 1), every method finds -3."""
    from stereomatch.datasets import synthetic
    from stereomatch.preprocess import to_gray

    s = synthetic.render_scene("slanted", width=96, height=64, ndisp=8)
    base = to_gray(s.left)
    left, right = base, np.roll(base, 3, axis=1)  # left(x) = right(x + 3): d = -3
    d = match(left, right, method=method, cost=cost, disparity_range=(-6, 1))
    core = d[8:-8, 16:-16]
    assert np.nanmedian(core) == pytest.approx(-3, abs=0.26) and np.nanmin(d) >= -6 and np.nanmax(d) < 2
    if method == "bm":  # the same as searching 0 .. 7 on the shifted pair, shifted back
        shifted = match(left, np.roll(right, -6, axis=1), method=method, cost=cost, ndisp=8)
        np.testing.assert_array_equal(d[:, 16:-16], shifted[:, 16:-16] - 6)


def test_disparity_range_checks_and_right_map():
    left, right = np.zeros((10, 40)), np.zeros((10, 40))
    for rng, msg in (((3, 1), "dmax must be >= dmin"), ((-30, 30), "not fewer than the width"), ((0.5, 3), "two ints")):
        with pytest.raises(ValueError, match=msg):
            match(left, right, method="bm", cost="sad", disparity_range=rng)
    with pytest.raises(ValueError, match="not both"):
        match(left, right, method="bm", cost="sad", ndisp=4, disparity_range=(0, 3))
    rng_ = np.random.default_rng(0)
    base = rng_.uniform(0, 255, (30, 60))
    r = match_result(base, np.roll(base, 2, axis=1), method="sgm", cost="census", disparity_range=(-5, 2))
    assert np.nanmedian(r.right[:, 10:-10]) == pytest.approx(-2)  # the right view's map, in its own terms


def test_match_cli_takes_a_disparity_range(tmp_path, capsys):
    rng = np.random.default_rng(0)
    base = rng.integers(0, 256, (40, 80)).astype(np.uint8)
    io.write_png(tmp_path / "l.png", base)
    io.write_png(tmp_path / "r.png", np.roll(base, 2, axis=1))  # d = -2
    args = ["match", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "--method", "bm", "--cost", "sad",
            "--set", "window=5", "--disparity-range", "-4", "3", "-o", str(tmp_path / "d.pfm")]  # fmt: skip
    assert cli.main(args) == 0, capsys.readouterr().err
    assert np.median(io.read_pfm(tmp_path / "d.pfm")[:, 8:-8]) == -2
    assert cli.main([*args, "--ndisp", "8"]) == 2 and "not both" in capsys.readouterr().err


def test_16_bit_and_float_views_read_losslessly_with_a_nodata_mask(tmp_path, capsys):
    rng = np.random.default_rng(0)
    right8 = rng.integers(0, 256, (40, 80)).astype(np.uint8)
    left8 = np.roll(right8, 3, axis=1)
    io.write_png(tmp_path / "l8.png", left8)
    io.write_png(tmp_path / "r8.png", right8)
    cv2.imwrite(str(tmp_path / "l16.png"), left8.astype(np.uint16) * 257)
    cv2.imwrite(str(tmp_path / "r16.png"), right8.astype(np.uint16) * 257)
    view, nodata = io.read_view(tmp_path / "l16.png")
    assert view.dtype == np.float64 and np.array_equal(view, left8) and not nodata.any()
    lf = left8.astype(np.float32)
    lf[5:10, 20:30] = np.nan  # no value there
    io.write_pfm(tmp_path / "lf.pfm", lf)
    io.write_pfm(tmp_path / "rf.pfm", right8.astype(np.float32))
    common = ["--method", "bm", "--cost", "sad", "--ndisp", "8", "--set", "window=5"]
    for name in ("8", "16"):
        assert cli.main(["match", str(tmp_path / f"l{name}.png"), str(tmp_path / f"r{name}.png"), *common, "-o",
                         str(tmp_path / f"d{name}.pfm")]) == 0  # fmt: skip
    np.testing.assert_array_equal(io.read_pfm(tmp_path / "d8.pfm"), io.read_pfm(tmp_path / "d16.pfm"))
    assert cli.main(["match", str(tmp_path / "lf.pfm"), str(tmp_path / "rf.pfm"), *common, "-o",
                     str(tmp_path / "df.pfm"), "--validity", str(tmp_path / "v.png")]) == 0  # fmt: skip
    d = io.read_pfm(tmp_path / "df.pfm")
    v = cv2.imread(str(tmp_path / "v.png"), cv2.IMREAD_UNCHANGED)
    assert np.isinf(d[5:10, 20:30]).all() and (v[5:10, 20:30] == 7).all() and (v[20:] == 0).all()
    assert np.median(d[20:, 10:]) == 3
