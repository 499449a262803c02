import json

import numpy as np
import pytest

from stereomatch import cli, io


@pytest.fixture
def scene_dir(tmp_path):
    dest = tmp_path / "occ"
    assert cli.main(["fetch", "synthetic", "--scene", "occlusion", "--dest", str(dest)]) == 0
    return dest


def test_match_and_evaluate(scene_dir, tmp_path, capsys):
    out = tmp_path / "d.pfm"
    rc = cli.main(
        [
            "match",
            str(scene_dir / "im0.png"),
            str(scene_dir / "im1.png"),
            "--method",
            "bm",
            "--cost",
            "sad",
            "--ndisp",
            "32",
            "--scale",
            "0.5",
            "--set",
            "window=7",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    assert "bm-sad" in capsys.readouterr().out
    d = io.read_pfm(out)
    assert d.shape == (90, 120) and d.max() < 16
    # evaluate against the half-size ground truth
    from stereomatch.preprocess import resize_disparity

    io.write_pfm(tmp_path / "gt.pfm", resize_disparity(io.read_pfm(scene_dir / "disp0.pfm"), 0.5))
    rc = cli.main(["evaluate", str(out), str(tmp_path / "gt.pfm"), "--json"])
    res = json.loads(capsys.readouterr().out)
    assert rc == 0 and res["corr"] > 0.7 and "bad2_nonocc" in res


def test_evaluate_with_mask(scene_dir, capsys):
    rc = cli.main(
        [
            "evaluate",
            str(scene_dir / "disp0.pfm"),
            str(scene_dir / "disp0.pfm"),
            "--mask",
            str(scene_dir / "mask0nocc.png"),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0 and "bad2_nonocc" in out and "0.0000" in out


@pytest.mark.parametrize(
    "args, msg",
    [
        (["--method", "nosuch", "--cost", "sad"], "unknown method 'nosuch'"),
        (["--method", "bm", "--cost", "l1"], "unknown cost 'l1'"),
        (["--method", "bm", "--cost", "sad", "--set", "window=4"], "options.bm.window=4: must be odd int >= 1"),
        (["--method", "bm", "--cost", "sad", "--set", "bogus=1"], "unknown option"),
        (["--method", "bm", "--cost", "sad", "--set", "novalue"], "--set needs key=value"),
        (["--method", "bm", "--cost", "sad", "--scale", "0"], "scale must be a positive number"),
    ],
)
def test_match_bad_input_exit_2(scene_dir, tmp_path, capsys, args, msg):
    out = tmp_path / "x.pfm"
    rc = cli.main(
        ["match", str(scene_dir / "im0.png"), str(scene_dir / "im1.png"), "--ndisp", "32", *args, "-o", str(out)]
    )
    err = capsys.readouterr().err
    assert rc == 2 and msg in err and err.count("\n") == 1
    assert not out.exists()


def test_match_missing_file_and_mismatched_sizes(tmp_path, capsys):
    io.write_png(tmp_path / "a.png", np.zeros((10, 20), np.uint8))
    io.write_png(tmp_path / "b.png", np.zeros((10, 21), np.uint8))
    base = ["--method", "bm", "--cost", "sad", "--ndisp", "4", "-o", str(tmp_path / "o.pfm")]
    assert cli.main(["match", str(tmp_path / "a.png"), str(tmp_path / "nope.png"), *base]) == 2
    assert "nope.png: no such file" in capsys.readouterr().err
    assert cli.main(["match", str(tmp_path / "a.png"), str(tmp_path / "b.png"), *base]) == 2
    assert "b.png: image size 21x10 differs" in capsys.readouterr().err


def test_evaluate_bad_pfm(tmp_path, capsys):
    (tmp_path / "bad.pfm").write_bytes(b"P5\n")
    assert cli.main(["evaluate", str(tmp_path / "bad.pfm"), str(tmp_path / "bad.pfm")]) == 2
    assert "bad.pfm" in capsys.readouterr().err


def test_methods_lists_every_option(capsys):
    from stereomatch import PAPER_METHODS as METHODS
    from stereomatch.listing import option_table
    from stereomatch.registry import user_options

    assert cli.main(["methods"]) == 0
    out = capsys.readouterr().out
    for m in METHODS:
        assert f"\n{m} [paper]:" in "\n" + out
        for name, default, _, _ in option_table(m):
            assert f"{name} = {default}" in out
    assert "steps: aggregation = 'none', refine = ()" in out
    assert "steps: aggregation = 'none', refine = ('lr_check', 'speckle', 'vote', 'fill', 'median')" in out  # sgm
    for step in ("aggregation step cbca", "refinement step lr_check", "refinement step vote", "cbca.arm = 17"):
        assert step in out
    for key in user_options("bm"):
        assert key in out  # cost options appear with their cost


def test_methods_shows_each_pipeline(capsys):
    """Each method as the steps it runs: cost, aggregation, its optimiser, the refinement chain."""
    from stereomatch import METHODS

    assert cli.main(["methods"]) == 0
    out = capsys.readouterr().out
    assert out.count("    pipeline: ") == len(METHODS)
    assert ("pipeline: cost slices -> no aggregation -> semi-global path sums (P1, P2); the winner of the sums, "
            "the right map from the same sums -> sub-pixel parabola -> lr_check -> speckle -> vote -> fill -> "
            "median") in out  # fmt: skip
    assert ("pipeline: cost slices -> no aggregation -> winner takes all on the window cost -> integer (subpixel: "
            "parabola) -> no refinement") in out  # fmt: skip
    assert "selection step equiangular: crossing of two lines" in out
    assert "pipeline: cost slices -> aggregation cbca -> winner takes all with a parabola" in out  # crossbased
    assert "pipeline: its own cost -> no aggregation -> OpenCV's own" in out


def test_preprocess_cli(scene_dir, tmp_path):
    out = tmp_path / "s.npz"
    assert cli.main(["preprocess", str(scene_dir), "--scale", "0.5", "-o", str(out)]) == 0
    b = io.read_preprocessed(out)
    assert b["left"].shape == (90, 120) and b["ndisp"] == 16 and b["nonocc"].dtype == bool


def test_match_list_option(scene_dir, tmp_path):
    out = tmp_path / "dwac.pfm"
    rc = cli.main(
        [
            "match",
            str(scene_dir / "im0.png"),
            str(scene_dir / "im1.png"),
            "--method",
            "dwac",
            "--cost",
            "sad",
            "--ndisp",
            "32",
            "--set",
            "windows=3,7",
            "--set",
            "subpixel=true",
            "-o",
            str(out),
        ]
    )
    assert rc == 0 and io.read_pfm(out).shape == (180, 240)
    assert cli._parse_value("3,9,15") == (3, 9, 15) and cli._parse_value("0.5") == 0.5


def test_version_has_one_source(capsys):
    from importlib.metadata import version

    import stereomatch

    assert stereomatch.__version__ == version("stereomatch")
    with pytest.raises(SystemExit):
        cli.main(["--version"])
    assert capsys.readouterr().out.strip() == f"stereomatch {version('stereomatch')}"
