import os

import numpy as np
import pytest

from stereomatch import io


@pytest.mark.parametrize("little", [True, False], ids=["little_endian", "big_endian"])
@pytest.mark.parametrize("shape", [(7, 5), (4, 6, 3)], ids=["gray_Pf", "colour_PF"])
def test_pfm_round_trip_bit_exact(tmp_path, rng, little, shape):
    a = rng.normal(size=shape).astype(np.float32)
    a.flat[3] = np.inf
    p = tmp_path / "a.pfm"
    io.write_pfm(p, a, little_endian=little)
    raw = p.read_bytes()
    assert raw.startswith(b"Pf\n" if len(shape) == 2 else b"PF\n")
    assert (b"\n-1\n" in raw) == little
    b = io.read_pfm(p)
    assert b.dtype == np.float32 and b.shape == shape
    assert a.tobytes() == b.tobytes()


def test_pfm_rows_stored_bottom_to_top(tmp_path):
    a = np.array([[1, 2], [3, 4]], np.float32)
    p = tmp_path / "a.pfm"
    io.write_pfm(p, a)
    payload = np.frombuffer(p.read_bytes()[-16:], "<f4")
    np.testing.assert_array_equal(payload, [3, 4, 1, 2])


def test_pfm_nan_written_as_inf(tmp_path):
    p = tmp_path / "n.pfm"
    io.write_pfm(p, np.array([[np.nan, 1.0]]))
    assert np.isposinf(io.read_pfm(p)[0, 0])


def _pfm_bytes(header: bytes, n: int) -> bytes:
    return header + np.zeros(n, "<f4").tobytes()


@pytest.mark.parametrize(
    "data, match",
    [
        pytest.param(_pfm_bytes(b"P6\n2 2\n-1\n", 4), "not a PFM", id="wrong_magic"),
        pytest.param(_pfm_bytes(b"Pf\n2 2\n-1\n", 3), "payload has 12 bytes", id="truncated"),
        pytest.param(_pfm_bytes(b"Pf\n2 2\n-1\n", 5), "needs 16", id="size_mismatch"),
        pytest.param(_pfm_bytes(b"Pf\nab 2\n-1\n", 4), "non-numeric PFM size", id="nonnumeric_size"),
        pytest.param(_pfm_bytes(b"Pf\n2 2\nx\n", 4), "non-numeric PFM scale", id="nonnumeric_scale"),
        pytest.param(b"Pf\n2", "truncated PFM header", id="truncated_header"),
        pytest.param(_pfm_bytes(b"Pf\n2 2\n0\n", 4), "invalid PFM scale", id="zero_scale"),
    ],
)
def test_pfm_bad_input_names_file(tmp_path, data, match):
    p = tmp_path / "bad.pfm"
    p.write_bytes(data)
    with pytest.raises(ValueError, match=match) as err:
        io.read_pfm(p)
    assert "bad.pfm" in str(err.value)


CALIB_2014 = """cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]
cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]
doffs=32.778
baseline=193.001
width=741
height=497
ndisp=70
isint=0
vmin=7
vmax=65
dyavg=0.23
dymax=0.379
"""

CALIB_2021 = """cam0=[1758.23 0 953.34; 0 1758.23 552.29; 0 0 1]
cam1=[1758.23 0 953.34; 0 1758.23 552.29; 0 0 1]
doffs=0
baseline=111.53
width=1920
height=1080
ndisp=290
vmin=55
vmax=142
"""


def test_calib_2014(tmp_path):
    p = tmp_path / "calib.txt"
    p.write_text(CALIB_2014)
    c = io.read_calib(p)
    assert c.cam0.shape == (3, 3) and c.cam0[0, 0] == pytest.approx(999.421)
    assert c.cam1[0, 2] == pytest.approx(326.96)
    assert (c.width, c.height, c.ndisp) == (741, 497, 70)
    assert c.isint is False and c.dymax == pytest.approx(0.379) and c.vmax == 65


def test_calib_2021_has_no_optional_keys(tmp_path):
    p = tmp_path / "calib.txt"
    p.write_text(CALIB_2021)
    c = io.read_calib(p)
    assert c.isint is None and c.dyavg is None and c.dymax is None and c.ndisp == 290


def test_calib_round_trip(tmp_path):
    c = io.parse_calib(CALIB_2014)
    io.write_calib(tmp_path / "c.txt", c)
    d = io.read_calib(tmp_path / "c.txt")
    np.testing.assert_allclose(d.cam0, c.cam0)
    assert d.ndisp == c.ndisp and d.dyavg == c.dyavg and d.isint == c.isint and d.vmax == c.vmax


@pytest.mark.parametrize(
    "edit, match",
    [
        pytest.param(lambda t: t.replace("ndisp=70\n", ""), "missing key.*ndisp", id="missing"),
        pytest.param(lambda t: t.replace("doffs=32.778", "doffs=abc"), "'doffs' is not a number", id="nonnumeric"),
        pytest.param(lambda t: t.replace("0 0 1]\ncam1", "0 1]\ncam1"), "must be 3x3", id="matrix_shape"),
        pytest.param(lambda t: t.replace("width=741", "width=74.5"), "positive integer", id="noninteger"),
        pytest.param(lambda t: t + "garbage\n", "not key=value", id="garbage_line"),
        pytest.param(lambda t: t.replace("isint=0", "isint=2"), "isint", id="isint"),
    ],
)
def test_calib_bad_input(tmp_path, edit, match):
    p = tmp_path / "calib.txt"
    p.write_text(edit(CALIB_2014))
    with pytest.raises(ValueError, match=match) as err:
        io.read_calib(p)
    assert "calib.txt" in str(err.value)


def test_png_mask_and_scaled_disparity(tmp_path, rng):
    img = rng.integers(0, 256, (5, 6, 3), dtype=np.uint8)
    io.write_png(tmp_path / "i.png", img)
    np.testing.assert_array_equal(io.read_image(tmp_path / "i.png"), img)
    mask = np.array([[255, 128, 0]], np.uint8)
    io.write_png(tmp_path / "m.png", mask)
    np.testing.assert_array_equal(io.read_mask(tmp_path / "m.png"), mask)
    io.write_png(tmp_path / "bad_mask.png", np.array([[255, 7]], np.uint8))
    with pytest.raises(ValueError, match="bad_mask.png.*0, 128 or 255"):
        io.read_mask(tmp_path / "bad_mask.png")
    raw = np.array([[0, 16, 160]], np.uint8)
    io.write_png(tmp_path / "truedisp.pgm.png", raw)
    d = io.read_scaled_disparity(tmp_path / "truedisp.pgm.png", 16)
    assert np.isposinf(d[0, 0]) and d[0, 1] == 1.0 and d[0, 2] == 10.0


def test_pair_size_mismatch_names_files(tmp_path):
    io.write_png(tmp_path / "im0.png", np.zeros((4, 5), np.uint8))
    io.write_png(tmp_path / "im1.png", np.zeros((4, 6), np.uint8))
    with pytest.raises(ValueError, match="im1.png: image size 6x4 differs from .*im0.png"):
        io.read_pair(tmp_path / "im0.png", tmp_path / "im1.png")


def test_unreadable_image(tmp_path):
    (tmp_path / "x.png").write_bytes(b"not a png")
    with pytest.raises(ValueError, match="x.png: not a readable image"):
        io.read_image(tmp_path / "x.png")


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with io.atomic_write(target) as fh:
            fh.write(b"partial")
            raise RuntimeError("boom")
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["out.bin"]


def test_preprocessed_round_trip(tmp_path, rng):
    arrays = dict(
        left=rng.random((3, 4)),
        right=rng.random((3, 4)),
        gt=np.ones((3, 4), np.float32),
        nonocc=np.ones((3, 4), bool),
        ndisp=np.int64(5),
        scale=np.float64(0.5),
    )
    io.write_preprocessed(tmp_path / "s.npz", **arrays)
    back = io.read_preprocessed(tmp_path / "s.npz")
    assert back["ndisp"] == 5 and back["scale"] == 0.5
    np.testing.assert_array_equal(back["left"], arrays["left"])
    (tmp_path / "bad.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match="bad.npz"):
        io.read_preprocessed(tmp_path / "bad.npz")


def test_preprocessed_gray_levels_stored_as_uint8_and_read_back_exactly(tmp_path, rng):
    levels = rng.integers(0, 256, (5, 6)).astype(np.float64)
    arrays = dict(left=levels, right=levels + 0.5, gt=np.ones((5, 6), np.float32),
                  nonocc=np.ones((5, 6), bool), ndisp=np.int64(4), scale=np.float64(1.0))  # fmt: skip
    io.write_preprocessed(tmp_path / "s.npz", **arrays)
    with np.load(tmp_path / "s.npz") as raw:
        assert raw["left"].dtype == np.uint8  # exact gray levels: 1 byte each
        assert raw["right"].dtype == np.float64  # not integers: kept as they are
    back = io.read_preprocessed(tmp_path / "s.npz")
    assert back["left"].dtype == back["right"].dtype == np.float64
    assert back["left"].tobytes() == levels.tobytes() and back["right"].tobytes() == (levels + 0.5).tobytes()
