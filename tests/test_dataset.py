"""Demonstration datasets: round trip, and clear errors naming file and field."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gavagai.errors import InputError
from gavagai.teacher.dataset import load_dataset, save_dataset
from gavagai.teacher.demos import Episode, Percept


def episodes():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 2, 41)
    demo = Episode(
        "d000",
        "demo",
        "a",
        np.array([0.5, 1.5]),
        np.array([0.0, -1.4]),
        rng.uniform(-0.5, 0.5, 8000).astype(np.float32),
        22050,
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
        22050,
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
