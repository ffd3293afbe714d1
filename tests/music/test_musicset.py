import shutil

import numpy as np
import pytest

from core.errors import DanceError
from core.music import musicset


def test_missing_system_packages_are_named_with_the_install_command(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setitem(musicset.SOUNDFONTS, "timgm6mb", "/nonexistent/TimGM6mb.sf2")
    with pytest.raises(DanceError) as err:
        musicset.check_system()
    text = str(err.value)
    assert "apt-get install mma" in text and "apt-get install fluidsynth" in text
    assert "timgm6mb-soundfont" in text


def test_plan_is_seeded_and_keeps_held_out_groups_out_of_training():
    pieces = ["beethoven/a.mxl", "mozart/b.mxl", "haydn/c.mxl", "corelli/d.mxl", "weber/e.mxl", "handel/f.mxl",
              "haydn/g.mxl", "mozart/h.mxl", "beethoven/i.mxl", "haydn/j.mxl", "mozart/k.mxl", "weber/l.mxl"]
    a = musicset.plan(20, 5, seed=3, clip_seconds=10, pieces=pieces)
    assert a == musicset.plan(20, 5, seed=3, clip_seconds=10, pieces=pieces)
    assert a != musicset.plan(20, 5, seed=4, clip_seconds=10, pieces=pieces)
    train_groups = {r["group"] for r in a if r["split"] == "train"}
    held = {r["group"] for r in a if r["split"] == "heldout_group"}
    assert held and not (held & train_groups)
    assert {r["soundfont"] for r in a if r["split"] == "heldout_soundfont"} == {musicset.HELDOUT_SOUNDFONT}
    assert musicset.HELDOUT_SOUNDFONT not in {r["soundfont"] for r in a if r["split"] == "train"}
    latin = [r for r in a if r["style"] == "salsa" and r["family"] == "chacha"]
    assert all(120 <= r["bpm"] <= 128 for r in latin)


needs_renderer = pytest.mark.skipif(
    shutil.which("mma") is None or shutil.which("fluidsynth") is None
    or not __import__("os").path.isfile(musicset.SOUNDFONTS["timgm6mb"]),
    reason="needs mma, fluidsynth and timgm6mb-soundfont (apt-get install mma fluidsynth timgm6mb-soundfont)")


@needs_renderer
def test_groove_render_is_audible_normalised_and_repeatable():
    recipe = [r for r in musicset.plan(2, 1, seed=0, clip_seconds=5, pieces=["mozart/k80/movement1.mxl"])
              if r["style"] == "salsa" and r["split"] == "train"][0]
    recipe["soundfont"] = "timgm6mb"
    clip = musicset.render_clip(recipe, timeout=30)
    assert len(clip) == 5 * musicset.RATE
    rms_db = 20 * np.log10(np.sqrt(np.mean(clip ** 2)))
    assert abs(rms_db - recipe["level_db"]) < 1.5 or np.abs(clip).max() > 0.98
    assert np.array_equal(clip, musicset.render_clip(recipe, timeout=30))


@needs_renderer
def test_a_render_that_runs_past_its_time_limit_fails_cleanly(tmp_path):
    mid = tmp_path / "long.mid"
    musicset.write_midi(str(mid), [(0, 0, [(0.0, 4.0, 60, 90), (20000.0, 1.0, 62, 90)])], bpm=60)
    with pytest.raises(RuntimeError, match="took over"):
        musicset.fluidsynth_render(str(mid), "timgm6mb", 0.3, str(tmp_path / "o.wav"), timeout=2)
