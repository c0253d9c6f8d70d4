"""Demonstration datasets: round trip, and clear errors naming file and field."""

from __future__ import annotations

import json
import zipfile
from io import BytesIO

import numpy as np
import pytest

from gavagai.errors import InputError
from gavagai.teacher.dataset import load_dataset, save_dataset
from gavagai.teacher.demos import Episode, Percept


def episodes(sample_rate: int = 22050):
    rng = np.random.default_rng(0)
    t = np.linspace(0, 2, 41)
    demo = Episode(
        "d000",
        "demo",
        "a",
        np.array([0.5, 1.5]),
        np.array([0.0, -1.4]),
        rng.uniform(-0.5, 0.5, 8000).astype(np.float32),
        sample_rate,
        gesture=rng.normal(size=(50, 2)),
        path_t=t,
        path_xy=np.c_[t, -1.4 + t],
        perceived=Percept(
            t=t, hand=np.c_[t, t], velocity=np.ones((41, 2)), object=np.zeros((41, 2))
        ),
    )
    test = Episode(
        "t000",
        "test",
        "a",
        np.array([0.1, 1.2]),
        np.array([0.1, -1.3]),
        rng.uniform(-0.5, 0.5, 4000).astype(np.float32),
        sample_rate,
    )
    return [demo, test]


def test_round_trip(tmp_path):
    eps = episodes()
    save_dataset(eps, tmp_path / "ds")
    back = load_dataset(tmp_path / "ds")
    assert [e.id for e in back] == ["d000", "t000"]
    a, b = eps[0], back[0]
    np.testing.assert_allclose(b.audio, a.audio, atol=0.6 / 32767)  # 16-bit PCM
    np.testing.assert_array_equal(b.path_xy, a.path_xy)
    np.testing.assert_array_equal(b.gesture, a.gesture)
    for k in Percept.names():
        np.testing.assert_array_equal(getattr(b.perceived, k), getattr(a.perceived, k))
    assert back[1].perceived is None
    assert back[1].path_t is None and back[1].role == "test"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_path_files_are_the_same_bytes_on_every_run(tmp_path):
    """Members carry a fixed date, not the time of writing (``np.savez_compressed``
    stamps the clock), so a dataset is a function of its episodes alone."""
    save_dataset(episodes(), tmp_path / "a")
    data = (tmp_path / "a" / "paths" / "d000.npz").read_bytes()
    with zipfile.ZipFile(BytesIO(data)) as z:
        assert {i.date_time for i in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert sorted(z.namelist()) == sorted(
            f"{k}.npy" for k in ["t", "xy", *(f"perceived_{n}" for n in Percept.names())]
        )
    with np.load(BytesIO(data)) as z:  # what numpy reads back
        np.testing.assert_array_equal(z["perceived_hand"], episodes()[0].perceived.hand)


def test_a_lesson_writes_what_save_dataset_writes(tmp_path):
    """The studio's lesson and ``save_dataset`` make one record and the same file bytes."""
    from gavagai.studio.lesson import Lesson
    from gavagai.teacher.speech import SAMPLE_RATE

    eps = episodes(SAMPLE_RATE)
    save_dataset(eps, tmp_path / "saved")
    lesson = Lesson(tmp_path / "lesson")
    for ep in eps:
        lesson.add(ep, {"word": "x"})
    saved = json.loads((tmp_path / "saved" / "manifest.json").read_text())
    taught = json.loads((tmp_path / "lesson" / "manifest.json").read_text())
    assert [r.pop("studio") for r in taught["records"]] == [{"word": "x"}] * 2
    assert taught == saved
    files = [p.relative_to(tmp_path / "saved") for p in (tmp_path / "saved").rglob("*.*")]
    assert len(files) == 5  # manifest, two wavs, one path, one gesture
    for rel in files:
        a, b = ((tmp_path / d / rel).read_bytes() for d in ("saved", "lesson"))
        assert a == b or rel.name == "manifest.json", rel


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda m: m.update(format="other"), "format"),
        (lambda m: m["records"][0].pop("start"), "records[0].start"),
        (lambda m: m["records"][1].update(role="train"), "records[1].role"),
        (lambda m: m["records"][0].update(object=[1.0]), "records[0].object"),
        (lambda m: m["records"][1].update(id="d000"), "records[1].id"),
        (lambda m: m["records"][0].update(path=None), "records[0].path"),
    ],
)
def test_bad_manifest_names_field(tmp_path, edit, field):
    folder = save_dataset(episodes(), tmp_path / "ds")
    manifest = json.loads((folder / "manifest.json").read_text())
    edit(manifest)
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError) as err:
        load_dataset(folder)
    assert "manifest.json" in str(err.value) and field in str(err.value)


def test_bad_path_arrays_name_the_file(tmp_path):
    folder = save_dataset(episodes(), tmp_path / "ds")
    t = np.array([0.0, 1.0, 0.5])
    np.savez(folder / "paths" / "d000.npz", t=t, xy=np.zeros((3, 2)))
    with pytest.raises(InputError, match=r"d000\.npz.*times must increase"):
        load_dataset(folder)
