"""The command line as a new user meets it: help that lists the choices, ndisp from calib.txt,
the usage line on a bare call, ``python -m stereomatch``, and a tune that says how to apply
what it chose."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import yaml

from stereomatch import cli, io, registry

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(REPO / "src"))


def _run(*args):
    return subprocess.run([sys.executable, "-m", "stereomatch", *args], capture_output=True, text=True, env=ENV,
                          timeout=300)  # fmt: skip


def test_python_dash_m_and_a_bare_call_show_the_usage():
    p = _run()
    assert p.returncode == 2 and p.stderr.startswith("usage: stereomatch") and "give a command" in p.stderr
    top = _run("--help")
    assert top.returncode == 0 and "``" not in top.stdout and "examples:" in top.stdout


def test_match_help_lists_the_methods_costs_and_scale(capsys):
    try:
        cli.main(["match", "--help"])
    except SystemExit as exc:
        assert exc.code == 0
    out = capsys.readouterr().out
    for name in (*registry.METHODS, *registry.COSTS):
        assert name in out
    assert "quarter size" in out and "resize factor" in out


def test_an_unknown_method_is_one_line_naming_the_choices(capsys):
    rc = cli.main(["match", "a.png", "b.png", "--method", "nope", "--cost", "sad", "--ndisp", "8", "-o", "x.pfm"])
    err = capsys.readouterr().err
    assert rc == 2 and "unknown method 'nope'; choose from" in err and "sgm" in err and err.count("\n") == 1


def test_ndisp_comes_from_the_calib_beside_the_left_image(tmp_path, capsys):
    rng = np.random.default_rng(0)
    right = rng.integers(0, 256, (40, 80)).astype(np.uint8)
    left = np.roll(right, 3, axis=1)
    cv2.imwrite(str(tmp_path / "im0.png"), left)
    cv2.imwrite(str(tmp_path / "im1.png"), right)
    args = ["match", str(tmp_path / "im0.png"), str(tmp_path / "im1.png"), "--method", "bm", "--cost", "sad",
            "--set", "window=5", "-o", str(tmp_path / "d.pfm")]  # fmt: skip
    assert cli.main(args) == 2 and "give --ndisp (no calib.txt beside it" in capsys.readouterr().err
    (tmp_path / "calib.txt").write_text(
        "cam0=[100 0 40; 0 100 20; 0 0 1]\ncam1=[100 0 40; 0 100 20; 0 0 1]\ndoffs=0\nbaseline=100\nwidth=80\n"
        "height=40\nndisp=8\n"
    )
    assert cli.main(args) == 0 and "ndisp 8" in capsys.readouterr().out
    d = io.read_pfm(tmp_path / "d.pfm")
    assert np.median(d[:, 10:]) == 3


def test_tune_prints_the_set_line_and_a_config_snippet(tmp_path, capsys):
    from stereomatch.datasets import fetch

    dirs = []
    for name in ("slanted", "occlusion"):
        dirs.append(fetch("synthetic", name, tmp_path / name, width=64, height=48, ndisp=12))
    rc = cli.main(["tune", *map(str, dirs), "--method", "sgm", "--cost", "census", "--rounds", "1", "--folds", "none",
                   "--set", "paths=4", "--set", "refine=lr_check"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    line = next(x.strip() for x in out.splitlines() if x.strip().startswith("--set "))
    snippet = yaml.safe_load("\n".join(x[4:] for x in out.split("or in a config:\n\n", 1)[1].splitlines()))
    chosen = snippet["options"]["sgm"]
    assert "paths" not in chosen and set(chosen) >= {"p2_gamma", "speckle.size"}
    assert line == " ".join(f"--set {k}={cli._value_text(v)}" for k, v in chosen.items())
    # the line applies as printed: every option it sets is accepted as it is written
    sets = cli._parse_sets(line.replace("--set ", "").split())
    assert registry.check_options("sgm", sets, cost="census")


def test_tune_reads_a_folder_in_the_2005_2006_layout(tmp_path, capsys):
    from stereomatch.datasets import synthetic

    for name in ("Aloe", "Baby1"):
        s = synthetic.render_scene("occlusion", width=80, height=60, ndisp=12, seed=len(name))
        d = tmp_path / "old" / name
        d.mkdir(parents=True)
        cv2.imwrite(str(d / "view1.png"), cv2.cvtColor(s.left, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(d / "view5.png"), cv2.cvtColor(s.right, cv2.COLOR_RGB2BGR))
        for f, g in (("disp1.png", s.disp), ("disp5.png", s.disp_right)):
            cv2.imwrite(str(d / f), np.where(np.isfinite(g), np.rint(g * 3), 0).astype(np.uint8))
    base = ["tune", str(tmp_path / "old" / "Aloe"), str(tmp_path / "old" / "Baby1"), "--method", "bm", "--cost",
            "sad", "--rounds", "1", "--folds", "none", "--work", str(tmp_path / "work")]  # fmt: skip
    assert cli.main(base) == 2 and "needs gt_divisor" in capsys.readouterr().err
    assert cli.main([*base, "--gt-divisor", "3"]) == 0
    assert "--set window=" in capsys.readouterr().out


def test_a_protocol_without_its_data_says_what_it_needs(tmp_path, capsys):
    (tmp_path / "config").mkdir()
    p = tmp_path / "config" / "p.yaml"
    p.write_text("sets:\n  q: {dataset: local, base_url: ../nowhere, scenes: [Teddy]}\n"
                 "  s: {dataset: synthetic, scenes: [slanted]}\nsplits:\n  x: {tune: [q], test: [s]}\n")  # fmt: skip
    rc = cli.main(["tune", "--method", "bm", "--cost", "sad", "--split", "x", "--protocol", str(p), "--work",
                   str(tmp_path / "w")])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "set 'q' reads its scenes from" in err and "download by name" in err and err.count("\n") == 1


def test_evaluate_split_scores_the_test_side_only(tmp_path, capsys):
    import json

    (tmp_path / "config").mkdir()
    p = tmp_path / "config" / "p.yaml"
    p.write_text("sets:\n  a: {dataset: synthetic, scenes: [slanted], width: 64, height: 48, ndisp: 12}\n"
                 "  b: {dataset: synthetic, scenes: [occlusion, lowtexture], width: 64, height: 48, ndisp: 12}\n"
                 "splits:\n  a-to-b: {tune: [a], test: [b]}\n")  # fmt: skip
    out = tmp_path / "scores.json"
    rc = cli.main(["evaluate-split", "--split", "a-to-b", "--protocol", str(p), "--work", str(tmp_path / "w"),
                   "--method", "bm", "--cost", "sad", "--set", "window=5", "--json", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0 and "test side of a-to-b (2 scenes)" in text and "| mean |" in text
    doc = json.loads(out.read_text())
    assert [r["scene"] for r in doc["scenes"]] == ["b/occlusion", "b/lowtexture"]
    assert not (tmp_path / "w" / "a").exists()  # the tune side was never fetched
    assert 0 <= doc["mean"]["bad2_nonocc"] <= 100 and doc["options"] == {"window": 5}
