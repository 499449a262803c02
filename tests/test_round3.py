"""Round three of "nothing silently wrong": one test per case a hostile probe found (each failed on
the main it was filed against). Case numbers are the issue's."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from helpers import scene

from stereomatch import io, match, metrics, protocol, registry, timing, tuning
from stereomatch.refinement import INVALID, RefineState, run
from stereomatch.refinement.lr_check import classify, classify_reference
from stereomatch.refinement.median import median, median_reference
from stereomatch.refinement.vote import vote, vote_reference

REPO = Path(__file__).resolve().parents[1]


def _shifted(d=4, h=40, w=80, seed=0):
    rng = np.random.default_rng(seed)
    right = rng.integers(0, 256, (h, w)).astype(np.float64)
    return np.roll(right, d, axis=1), right


# 1 -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cost", ["sad", "mse"])
def test_1_bm_applies_cbca_on_the_fused_costs(cost):
    left, right, gt, nonocc, ndisp = scene("occlusion")
    plain = match(left, right, method="bm", cost=cost, ndisp=ndisp, window=5)
    agg = match(left, right, method="bm", cost=cost, ndisp=ndisp, window=5, aggregation="cbca")
    ref = match(left, right, method="bm", cost=cost, ndisp=ndisp, window=5, aggregation="cbca", reference=True)
    assert not np.array_equal(plain, agg)  # the step acts
    np.testing.assert_array_equal(agg, ref)  # and as the streamed path applies it


@pytest.mark.parametrize("method", ["opencv_bm", "opencv_sgbm"])
def test_1_a_method_with_its_own_cost_refuses_cost_steps(method):
    left, right = _shifted()
    with pytest.raises(ValueError, match=rf"options.{method}.aggregation='cbca': method {method} brings its own cost"):
        match(left, right, method=method, cost="native", ndisp=16, aggregation="cbca")
    with pytest.raises(ValueError, match=rf"options.{method}.refine=.*'subpixel' reads the cost slices"):
        match(left, right, method=method, cost="native", ndisp=16, refine=["subpixel"])
    with pytest.raises(ValueError, match="brings its own cost"):  # at config validation too
        registry.check_options(method, {"aggregation": "cbca"})


# 2 -------------------------------------------------------------------------------------------
def test_2_median_holes_do_not_vote():
    d = np.full((7, 9), np.nan, np.float32)
    d[:, 4] = 6.0  # a one-pixel valid column between holes
    out = median(d, 3)
    np.testing.assert_array_equal(out[:, 4], 6.0)
    assert np.isnan(out[:, :4]).all() and np.isnan(out[:, 5:]).all()
    rng = np.random.default_rng(1)
    m = rng.uniform(0, 30, (23, 31)).astype(np.float32)
    for size in (3, 5):
        np.testing.assert_array_equal(median(m, size), cv2.medianBlur(m, size))  # no holes: OpenCV's median
        holes = m.copy()
        holes[rng.random(m.shape) < 0.3] = np.nan
        np.testing.assert_array_equal(median(holes, size), median_reference(holes, size))
        valid = ~np.isnan(holes)
        assert np.array_equal(~np.isnan(median(holes, size)), valid)
        assert np.nanmin(median(holes, size)) >= np.nanmin(holes)  # nothing pulled towards 0


def test_2_sgm_with_median_after_the_check_sets_no_valid_pixel_to_zero():
    left, right, gt, nonocc, ndisp = scene("occlusion")
    checked = match(left, right, method="sgm", cost="census", ndisp=ndisp, refine=["lr_check"])
    both = match(left, right, method="sgm", cost="census", ndisp=ndisp, refine=["lr_check", "median"])
    valid = ~np.isnan(checked)
    assert (~np.isnan(both) == valid).all()
    zeroed = valid & (both == 0) & (checked > 1)
    assert not zeroed.any()


# 3 -------------------------------------------------------------------------------------------
@pytest.fixture
def bad_step(tmp_path, monkeypatch):
    """A generated plugin refinement step (registered through a dist-info) whose output the
    test chooses: ``BAD["out"]`` is a function of the map."""
    from helpers import plugin_site

    source = ("from stereomatch.spec import RefinementSpec\nOUT = {}\ndef apply(state):\n"
              "    state.disp = OUT['out'](state.disp)\n"
              "SPEC = RefinementSpec(name='badstep', summary='writes what the test says', apply=apply)\n")  # fmt: skip
    eps = "[stereomatch.refinements]\nbadstep = stereomatch_badstep:SPEC\n"
    site = plugin_site(tmp_path / "site", "stereomatch-badstep", eps, {"stereomatch_badstep": source})
    monkeypatch.syspath_prepend(str(site))
    registry._reload()
    import stereomatch_badstep

    yield stereomatch_badstep.OUT
    registry._reload()


@pytest.mark.parametrize(
    "out, message",
    [
        (lambda d: d - 1000, r"refinement step 'badstep' \(after method 'bm'\) returned \d+ disparities outside"),
        (lambda d: np.full_like(d, np.inf), "outside"),
        (lambda d: d[:37, :60], r"returned a map of shape \(37, 60\)"),
        (lambda d: d.tolist(), "returned a list as its map"),
        (lambda d: np.full_like(d, np.nan), r"refinement step 'badstep' \(after method 'bm'\) returned a map with no "
                                            "valid disparity"),
    ],
)  # fmt: skip
def test_3_every_step_map_is_checked(bad_step, out, message):
    bad_step["out"] = out
    left, right = _shifted(h=40, w=80)
    with pytest.raises(ValueError, match=message):
        match(left, right, method="bm", cost="sad", ndisp=8, refine=["badstep"])


def test_3_a_step_that_writes_nan_labels_it_invalid(bad_step):
    def holes(d):
        d = d.copy()
        d[0, :5] = np.nan
        return d

    bad_step["out"] = holes
    state = RefineState.start(np.full((4, 8), 2.0, np.float32), None, None, None, 8, None)
    run(state, ["badstep"], {})
    assert (state.labels[0, :5] == INVALID).all() and (state.labels[1:] == 0).all()


# 4 -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [2048, 3000, 4096])
def test_4_speckle_range_cannot_wrap(value):
    with pytest.raises(ValueError, match=rf"options.sgm.speckle.range={value}: must be number >= 0 and <= 127.9"):
        registry.check_options("sgm", {"speckle_range": value}, cost="census")


def test_4_the_largest_speckle_range_keeps_a_connected_map():
    from stereomatch.refinement.speckle import MAX_RANGE, speckles

    d = np.tile(np.arange(40, dtype=np.float32), (10, 1))
    assert not speckles(d, 20, MAX_RANGE).any()  # one big region, nothing removed


# 5 -------------------------------------------------------------------------------------------
def test_5_evaluate_refuses_a_label_mask_and_read_nonocc_is_boolean(tmp_path):
    gt = np.tile(np.linspace(2, 10, 30, dtype=np.float32), (20, 1))
    disp = gt.copy()
    disp[:, :10] += 5  # wrong where the mask says occluded
    labels = np.full(gt.shape, 255, np.uint8)
    labels[:, :10] = 128
    cv2.imwrite(str(tmp_path / "mask0nocc.png"), labels)
    with pytest.raises(ValueError, match=r"nonocc mask must be boolean .* values \[128, 255\].*read_nonocc"):
        metrics.evaluate(disp, gt, io.read_mask(tmp_path / "mask0nocc.png"))
    nonocc = io.read_nonocc(tmp_path / "mask0nocc.png")
    assert nonocc.dtype == bool and nonocc.sum() == 20 * 20
    e = metrics.evaluate(disp, gt, nonocc)
    assert e["bad2_nonocc"] == 0 and e["bad2_all"] == pytest.approx(100 / 3)
    assert metrics.evaluate(disp, gt, nonocc.astype(np.uint8))["bad2_nonocc"] == 0  # 0/1 numbers are fine
    with pytest.raises(ValueError, match="mask must be boolean"):
        metrics.correlation(disp, gt, labels)


# 6 -------------------------------------------------------------------------------------------
def _signatures() -> int:
    """Compiled signatures of every numba kernel of the loaded stereomatch modules."""
    import numba.core.registry

    n = 0
    for name, mod in list(sys.modules.items()):
        if not name.startswith("stereomatch"):
            continue
        for obj in vars(mod).values():
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                n += len(obj.signatures)
    return n


@pytest.mark.parametrize(
    "method, cost",
    [("bm", "sad"), ("bm", "mse"), ("bmdp", "sad"), ("bp", "sad"), ("sgm", "census"), ("crossbased", "census")],
)
def test_6_the_timed_call_compiles_nothing(method, cost):
    """The warm-up runs on a crop of the timed pair, so the kernels the timed call needs are
    compiled (or loaded) before the clock starts — for 8-bit pairs as well as others."""
    s = __import__("stereomatch.datasets.synthetic", fromlist=["x"]).render_scene("slanted", width=96, height=64,
                                                                                   ndisp=12)  # fmt: skip
    from stereomatch.preprocess import to_gray

    left, right = np.rint(to_gray(s.left)), np.rint(to_gray(s.right))  # 8-bit grey levels, as loaded
    timing.warm_up(method, cost, left, right)
    before = _signatures()
    timing.timed_match(left, right, method=method, cost=cost, ndisp=12, warm=False)
    assert _signatures() == before


# 7 -------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name, fam",
    [("Sword1E", "sword"), ("Sword1", "sword"), ("baby_1", "baby"), ("Baby3", "baby"), ("ArtL", "art"),
     ("PianoL", "piano"), ("Piano-imperfect", "piano"), ("MotorcycleE", "motorcycle"), ("Playtable", "playtable"),
     ("PlaytableP", "playtable"), ("Cloth.2", "cloth")],
)  # fmt: skip
def test_7_family_of_variant_names(name, fam):
    assert protocol.family(name) == fam


def test_7_a_split_with_sword1_and_sword1e_is_refused(tmp_path):
    (tmp_path / "config").mkdir()
    p = tmp_path / "config" / "p.yaml"
    p.write_text(yaml.safe_dump({"sets": {"a": {"dataset": "synthetic", "scenes": ["Sword1"]},
                                          "b": {"dataset": "synthetic", "scenes": ["Sword1E", "baby_1"]}},
                                 "splits": {"s": {"tune": ["a"], "test": ["b"]}}}))  # fmt: skip
    with pytest.raises(ValueError, match="family 'sword' is on both sides"):
        protocol.split(protocol.load(p), "s")


# 8, 9 and 18 ------------------------------------------------------------------------------------
def _legacy_scene(folder: Path, divisor: int = 3):
    """A 2005/2006-layout folder (view1/view5, disp1/disp5 PNG times ``divisor``)."""
    from stereomatch.datasets import synthetic

    s = synthetic.render_scene("occlusion", width=80, height=60, ndisp=12)
    folder.mkdir(parents=True)
    cv2.imwrite(str(folder / "view1.png"), cv2.cvtColor(s.left, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(folder / "view5.png"), cv2.cvtColor(s.right, cv2.COLOR_RGB2BGR))
    for name, d in (("disp1.png", s.disp), ("disp5.png", s.disp_right)):
        cv2.imwrite(str(folder / name), np.where(np.isfinite(d), np.rint(d * divisor), 0).astype(np.uint8))
    return s


def _protocol_file(tmp_path, data, divisor) -> Path:
    (tmp_path / "config").mkdir(exist_ok=True)
    p = tmp_path / "config" / "p.yaml"
    p.write_text(yaml.safe_dump({
        "sets": {"old": {"dataset": "local", "base_url": str(data), "gt_divisor": divisor, "scenes": ["Aloe"]}},
        "splits": {"s": {"tune": ["old"], "test": ["old"]}},
    }))  # fmt: skip
    return p


def test_8_a_scene_fetched_with_other_options_is_fetched_again(tmp_path):
    data = tmp_path / "data"
    _legacy_scene(data / "Aloe", divisor=3)
    work = tmp_path / "work"
    refs = protocol._refs(protocol.load(_protocol_file(tmp_path, data, 3)), ["old"], "tune", "s")
    (folder,) = protocol.materialise(refs, work)
    first = io.read_pfm(folder / "disp0.pfm")
    refs = protocol._refs(protocol.load(_protocol_file(tmp_path, data, 1.5)), ["old"], "tune", "s")
    (folder,) = protocol.materialise(refs, work)
    np.testing.assert_allclose(io.read_pfm(folder / "disp0.pfm")[np.isfinite(first)], 2 * first[np.isfinite(first)])
    mtime = (folder / "disp0.pfm").stat().st_mtime_ns
    protocol.materialise(refs, work)  # same options: reused as it is
    assert (folder / "disp0.pfm").stat().st_mtime_ns == mtime


@pytest.mark.parametrize("divisor", [1e30, float("nan"), 0, -3, "3"])
def test_9_gt_divisor_out_of_range_is_refused(tmp_path, divisor):
    from stereomatch.datasets import FetchOptions

    with pytest.raises(ValueError, match="gt_divisor"):
        FetchOptions(gt_divisor=divisor)
    data = tmp_path / "data"
    data.mkdir()
    with pytest.raises(ValueError, match=r"p.yaml: set 'old': gt_divisor=.*must be a number in \(0, 64\]"):
        protocol.load(_protocol_file(tmp_path, data, divisor))


def test_9_tuning_refuses_to_choose_when_every_candidate_fails(tmp_path):
    left, right, gt, nonocc, ndisp = scene("occlusion")
    wrong = np.full_like(gt, 1000.0)  # a ground truth that fits nothing
    scenes = [tuning.TuneScene(n, left, right, wrong, nonocc, ndisp) for n in ("a", "b")]
    with pytest.raises(ValueError, match="every candidate scores 100 % bad-2"):
        tuning.tune("bm", "sad", scenes, space={"window": (3, 5)}, folds="none")


def test_18_a_protocol_key_typo_is_one_line(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    p = _protocol_file(tmp_path, data, 3)
    doc = yaml.safe_load(p.read_text())
    doc["sets"]["old"]["gt_divisr"] = doc["sets"]["old"].pop("gt_divisor")
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError, match=r"p.yaml: set 'old': unknown key 'gt_divisr'; keys: .*gt_divisor"):
        protocol.load(p)
    doc["splits"]["s"] = {"tune": "old", "test": ["old"]}  # a side that is a string, not a list
    doc["sets"]["old"]["gt_divisor"] = doc["sets"]["old"].pop("gt_divisr")
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError, match="split 's' needs 'tune' and 'test' lists"):
        protocol.load(p)


@pytest.mark.parametrize("line", ["[1, 2]", "null", '{"tag": 1}', '"text"'])
def test_18_a_corrupt_tune_cache_line_is_named(tmp_path, line):
    left, right, gt, nonocc, ndisp = scene("occlusion")
    scenes = [tuning.TuneScene(n, left, right, gt, nonocc, ndisp) for n in ("a", "b")]
    cache = tmp_path / "cache.jsonl"
    cache.write_text('{"cut short\n' + line + "\n")
    with pytest.raises(ValueError, match=r"cache.jsonl, line 2: not a tuning-cache record"):
        tuning.tune("bm", "sad", scenes, space={"window": (3, 5)}, folds="none", cache=cache)


# 10 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["cbca_arm", "vote_arm"])
def test_10_an_arm_beyond_int16_is_refused(key):
    named = key.replace("_", ".")  # cbca_arm, the 0.3 spelling, is cbca.arm
    with pytest.raises(ValueError, match=rf"options.crossbased.{named}=32800: must be int >= 1 and <= 32767"):
        registry.check_options("crossbased", {key: 32800}, cost="census")
    from stereomatch.aggregation.cbca import arms

    with pytest.raises(ValueError, match=r"arm length 32800: must be in \[1, 32767\]"):
        arms(np.zeros((3, 4)), 20.0, 32800)


# 11 ------------------------------------------------------------------------------------------
def test_11_a_fifo_as_tune_cache_is_refused_at_once(tmp_path):
    left, right, gt, nonocc, ndisp = scene("occlusion")
    scenes = [tuning.TuneScene(n, left, right, gt, nonocc, ndisp) for n in ("a", "b")]
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    result = {}

    def go():
        try:
            tuning.tune("bm", "sad", scenes, space={"window": (3, 5)}, folds="none", cache=fifo)
        except ValueError as exc:
            result["error"] = str(exc)

    t = threading.Thread(target=go, daemon=True)
    t.start()
    t.join(60)
    if t.is_alive():  # unblock the writer so that the test process can exit
        with open(fifo, "rb"):
            pass
        pytest.fail("tune blocked on a FIFO cache")
    assert "not a regular file" in result["error"] and str(fifo) in result["error"]


# 12 ------------------------------------------------------------------------------------------
def test_12_a_concurrent_fetchs_staging_folder_is_not_stale(tmp_path):
    """The staging folder of a live fetch (another process) survives a second fetch's cleanup;
    a dead process's staging folder is removed."""
    from stereomatch.datasets.layout import clean_stale, staging_folder

    dest = tmp_path / "work" / "Aloe"
    dest.parent.mkdir(parents=True)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        mine = staging_folder(dest, pid=live.pid)
        dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
        gone = staging_folder(dest, pid=int(dead.stdout))
        clean_stale(dest)
        assert mine.is_dir() and not gone.exists()
    finally:
        live.kill()
        live.wait()
    clean_stale(dest)
    assert not mine.exists()


def test_12_two_tunes_sharing_a_fresh_work_folder_both_succeed(tmp_path):
    data = tmp_path / "data"
    for name in ("Aloe", "Baby1"):
        _legacy_scene(data / name)
    (tmp_path / "config").mkdir()
    p = tmp_path / "config" / "p.yaml"
    p.write_text(yaml.safe_dump({
        "sets": {"old": {"dataset": "local", "base_url": str(data), "gt_divisor": 3, "scenes": ["Aloe", "Baby1"]},
                 "other": {"dataset": "synthetic", "scenes": ["slanted"]}},
        "splits": {"s": {"tune": ["old"], "test": ["other"]}},
    }))  # fmt: skip
    work = tmp_path / "work"
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    cmd = [sys.executable, "-m", "stereomatch.cli", "tune", "--method", "bm", "--cost", "sad", "--split", "s",
           "--protocol", str(p), "--work", str(work), "--rounds", "1", "--folds", "none"]  # fmt: skip
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) for _ in "ab"]
    outs = [pr.communicate(timeout=600) for pr in procs]
    assert [pr.returncode for pr in procs] == [0, 0], [o[1][-2000:] for o in outs]


# 14 ------------------------------------------------------------------------------------------
def test_14_reproduction_of_a_run_without_paper_combinations():
    import pandas as pd

    from stereomatch import tables

    scores = pd.DataFrame([dict(dataset="synthetic", scene="occlusion", method="sgm", cost="census", corr_all=0.9,
                                corr=0.9, width=64, height=48, ndisp=12, density_all=100.0)])  # fmt: skip
    t3 = tables.table3(scores)
    text = tables.reproduction_markdown(t3, tables.claims(scores), scores)
    assert "Nothing to compare" in text and "sgm-census" in text


# 16, 17 ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "opts, message",
    [({"speckle_size": 3_000_000_000}, "options.sgm.speckle.size=3000000000: must be int >= 0, at most 2147483647"),
     ({"vote_min": 10**20}, r"options.sgm.vote.min=100000000000000000000: must be int >= 0 and <= 1e\+06")],
)  # fmt: skip
def test_16_values_the_kernels_cannot_take_are_refused_at_the_check(opts, message):
    with pytest.raises(ValueError, match=message):
        registry.check_options("sgm", opts, cost="census")


def test_17_a_fixed_parameter_leaves_the_tune_space():
    left, right, gt, nonocc, ndisp = scene("occlusion")
    scenes = [tuning.TuneScene(n, left, right, gt, nonocc, ndisp) for n in ("a", "b")]
    r = tuning.tune("sgm", "census", scenes, space={"speckle_size": (0, 20), "paths": (4, 8)}, fixed={"paths": 4},
                    folds="none", rounds=1)  # fmt: skip
    assert set(r.chosen) == {"speckle_size"} and "paths" not in r.space
    with pytest.raises(ValueError, match="no parameter left to tune"):
        tuning.tune("bm", "sad", scenes, space={"window": (3, 5)}, fixed={"window": 9}, folds="none")


# 24 ------------------------------------------------------------------------------------------
def test_24_lr_check_on_a_slanted_surface_calls_wrong_matches_mismatched():
    """A slanted plane (slope 1/4 px per px) seen by both views, with 20 wrong matches on the
    visible surface: every one is a mismatch (the epipolar line meets the right map), none is
    called occluded; the true occlusion at the left border stays occluded."""
    h, w = 30, 120
    xs = np.arange(w, dtype=np.float32)
    left = np.tile(4 + xs / 4, (h, 1)).astype(np.float32)  # d(x) = 4 + x / 4
    # right map: x_r = x - d(x) = 3x/4 - 4, so x = (x_r + 4) * 4 / 3 and d_R(x_r) = 4 + (x_r + 4) / 3
    right = np.tile(4 + (xs + 4) / 3, (h, 1)).astype(np.float32)
    rng = np.random.default_rng(0)
    ys, xw = rng.integers(0, h, 20), rng.integers(30, 110, 20)
    left[ys, xw] += rng.choice([-3, 3], 20).astype(np.float32)
    kind = classify(left, right, 1.0, 40)
    np.testing.assert_array_equal(kind, classify_reference(left, right, 1.0, 40))
    assert (kind[ys, xw] == 2).all()
    assert (kind[:, :4] == 1).all()  # x - d(x) < 0: no right pixel, occluded


def test_24_lr_threshold_takes_part_in_the_decision():
    """The line meets the right map between two samples 1.5 px apart: one surface for a
    threshold of 1.6 (a mismatch), an occlusion boundary for 1.0 (occluded)."""
    right = np.full((1, 30), 30.0, np.float32)
    right[0, 13], right[0, 12] = 7.9, 6.4  # f(7) = -0.9, f(8) = +1.6: a sign change
    left = np.full((1, 30), 2.0, np.float32)  # x = 20 fails: right[18] = 30
    for t, expected in ((1.0, 1), (1.6, 2), (2.0, 2)):
        kind = classify(left, right, t, 10)
        assert kind[0, 20] == expected, t
        np.testing.assert_array_equal(kind, classify_reference(left, right, t, 10))
    right[0, 13] = 7.6  # f(7) = -0.6: touches the sample within t / 2 for t >= 1.2
    assert classify(left, right, 1.0, 10)[0, 20] == 1 and classify(left, right, 1.25, 10)[0, 20] == 2


# 25 ------------------------------------------------------------------------------------------
def test_25_region_voting_needs_more_than_tau_s_votes():
    view = np.zeros((1, 30), np.float32)
    d = np.full((1, 30), 4.0, np.float32)
    d[0, 0] = np.nan
    # one row, arm 20: pixel 0 sees exactly 20 valid neighbours (x = 1 .. 20)
    assert np.isnan(vote(d, view, 8, arm=20, min_votes=20, ratio=0.4)[0, 0])
    assert vote(d, view, 8, arm=20, min_votes=19, ratio=0.4)[0, 0] == 4.0
    np.testing.assert_array_equal(vote(d, view, 8, arm=20, min_votes=20), vote_reference(d, view, 8, arm=20,
                                                                                           min_votes=20))  # fmt: skip


# 26 ------------------------------------------------------------------------------------------
def test_26_each_step_names_the_rule_it_implements():
    from stereomatch.aggregation import cbca
    from stereomatch.refinement import fill

    assert "Hirschmüller" in fill.__doc__ and "Mei et al.'s rule" in fill.__doc__
    assert "Zhang" in cbca.__doc__ and "Mei et al.'s" in cbca.__doc__
    text = (REPO / "docs" / "methods.md").read_text()
    assert "Hirschmüller's rule" in text and "Zhang et al.'s single-threshold" in text


# 15 and 19 -------------------------------------------------------------------------------------
SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"


def _config(**over):
    from stereomatch.plan import merge_configs

    base = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    return merge_configs(base, over)


def test_15_local_scenes_are_checked_against_their_size_and_gt_divisor(tmp_path):
    from stereomatch import pipeline_config

    _legacy_scene(tmp_path / "data" / "Aloe")
    base = {"download": {"base_urls": {"local": str(tmp_path / "data")}}, "figures": {"grid_scenes": []}}
    cfg = _config(scenes=[{"dataset": "local", "scene": "Aloe", "gt_divisor": 3}], methods=["bm"],
                  options={"bm": {"window": 999}}, **base)  # fmt: skip
    with pytest.raises(ValueError, match=r"options.bm \(scene local/Aloe\).window=999: window larger than the 80x60"):
        pipeline_config.check(cfg, SCHEMA)
    cfg = _config(scenes=[{"dataset": "local", "scene": "Aloe", "gt_divisor": 3}], methods=["crossbased"],
                  costs=["census"], options={"crossbased": {"cbca_arm": 5000}}, **base)  # fmt: skip
    with pytest.raises(ValueError, match=r"cbca.arm=5000: arm longer than the 80x60 image"):
        pipeline_config.check(cfg, SCHEMA)
    cfg = _config(scenes=[{"dataset": "local", "scene": "Aloe", "gt_divisor": float("nan")}], **base)
    with pytest.raises(ValueError, match=r"gt_divisor = nan: must be a number in \(0, 64\]"):
        pipeline_config.check(cfg, SCHEMA)
    cfg = _config(scenes=[{"dataset": "local", "scene": "Aloe"}], **base)
    with pytest.raises(ValueError, match=r"disp1.png is an integer-scaled ground truth: give the size factor"):
        pipeline_config.check(cfg, SCHEMA)


def test_19_every_problem_of_a_config_is_reported_once():
    from stereomatch import pipeline_config

    cfg = _config(methods=["sgmm", "bm", "sgm"], scale="0.5", options={"bm": {"windw": 3}, "sgm": {"paths": 5}})
    with pytest.raises(ValueError) as exc:
        pipeline_config.check(cfg, SCHEMA)
    lines = str(exc.value).splitlines()
    assert lines[0] == "invalid config (4 problems):" and len(lines) == 5
    for text in ("methods.0 = 'sgmm'", "scale = '0.5'", "unknown option(s) ['windw']", "options.sgm.paths=5"):
        assert sum(text in line for line in lines) == 1, text


def test_19_through_snakemake_no_traceback(tmp_path):
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "config.yaml").write_text((REPO / "config" / "config.yaml").read_text())
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump({"methods": ["sgmm"], "options": {"bm": {"windw": 3}}}))
    p = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory", str(tmp_path),
                        "-n", "--configfile", str(tmp_path / "bad.yaml")], capture_output=True, text=True,
                       timeout=300)  # fmt: skip
    out = p.stdout + p.stderr
    assert p.returncode != 0 and "invalid config (2 problems):" in out
    assert "Traceback" not in out and 'File "' not in out, out[-2000:]


# 21 ------------------------------------------------------------------------------------------
def test_21_an_unused_cost_window_does_not_refuse_a_small_image():
    img = np.random.default_rng(0).uniform(0, 255, (3, 40))
    d = match(img, np.roll(img, 2, 1), method="bm", cost="sad", ndisp=4, window=3)
    assert d.shape == (3, 40)


def test_21_the_yaml_hint_only_for_a_yaml_exponent():
    with pytest.raises(ValueError) as exc:
        registry.check_options("bm", {"window": "abc"})
    assert "YAML" not in str(exc.value)
    with pytest.raises(ValueError, match=r"write 1.0e\+8"):
        registry.check_options("sgm", {"speckle_size": "1e8"})


def test_21_a_failed_fetch_names_the_scene_not_the_staging_folder(tmp_path):
    from stereomatch import datasets

    src = tmp_path / "src" / "Bad"
    src.mkdir(parents=True)
    for name in ("im0.png", "im1.png"):
        cv2.imwrite(str(src / name), np.zeros((20, 30), np.uint8))
    (src / "disp0.pfm").write_bytes(b"Pf\n30 20\n-1\n" + b"\0" * 10)  # truncated
    (src / "calib.txt").write_text("ndisp=8\n")
    with pytest.raises(ValueError) as exc:
        datasets.fetch("local", "Bad", tmp_path / "out" / "Bad", base_url=str(tmp_path / "src"))
    assert "/.Bad." not in str(exc.value)


# 22 ------------------------------------------------------------------------------------------
def test_22_match_output_in_a_missing_folder_is_refused_before_work(tmp_path, capsys):
    from stereomatch import cli

    left, right = _shifted()
    for name, img in (("l.png", left), ("r.png", right)):
        cv2.imwrite(str(tmp_path / name), img.astype(np.uint8))
    (tmp_path / "afile").write_text("x")
    for out, why in ((tmp_path / "nonexistent" / "x.pfm", "does not exist"), (tmp_path / "afile" / "x.pfm",
                                                                               "is a file, not a folder")):  # fmt: skip
        rc = cli.main(["match", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "--method", "bm", "--cost", "sad",
                       "--ndisp", "8", "-o", str(out)])  # fmt: skip
        err = capsys.readouterr().err
        assert rc == 2 and why in err and err.count("\n") == 1
    assert not (tmp_path / "nonexistent").exists()


# 23 ------------------------------------------------------------------------------------------
def test_23_a_refetch_keeps_the_users_files(tmp_path):
    from stereomatch import datasets

    dest = tmp_path / "s"
    datasets.fetch("synthetic", "slanted", dest, width=48, height=32, ndisp=8)
    (dest / "NOTES.txt").write_text("mine")
    (dest / "runs").mkdir()
    (dest / "runs" / "a.pfm").write_text("x")
    datasets.fetch("synthetic", "slanted", dest, width=64, height=40, ndisp=8)
    assert (dest / "NOTES.txt").read_text() == "mine" and (dest / "runs" / "a.pfm").read_text() == "x"
    assert io.read_pfm(dest / "disp0.pfm").shape == (40, 64)
    datasets.fetch("synthetic", "slanted", dest, width=48, height=32, ndisp=8)  # and again: still kept
    assert (dest / "NOTES.txt").read_text() == "mine"


def test_16_a_scale_that_cannot_be_held_is_one_line(tmp_path, capsys):
    from stereomatch import cli
    from stereomatch.datasets import fetch

    dirs = [fetch("synthetic", n, tmp_path / n, width=64, height=48, ndisp=12) for n in ("slanted", "occlusion")]
    rc = cli.main(["tune", *map(str, dirs), "--method", "bm", "--cost", "sad", "--scale", "100000", "--folds", "none"])
    err = capsys.readouterr().err
    assert rc == 2 and "scale 100000 makes the 64x48 image" in err and "lower the scale" in err
    assert err.count("\n") == 1


def test_21_a_derived_ground_truth_error_names_the_file_it_came_from(tmp_path):
    from stereomatch import datasets

    _legacy_scene(tmp_path / "keep" / "Aloe")
    cv2.imwrite(str(tmp_path / "keep" / "Aloe" / "disp1.png"), np.zeros((60, 80), np.uint8))  # no known pixel
    with pytest.raises(ValueError) as exc:
        datasets.fetch("local", "Aloe", tmp_path / "out" / "Aloe", base_url=str(tmp_path / "keep"), gt_divisor=3)
    msg = str(exc.value)
    assert "keep/Aloe/disp1.png" in msg and "/.Aloe." not in msg and "out/Aloe/disp0.pfm" not in msg, msg
