"""Every field and file of a dataset is checked before any work (docs/dataset.md)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import soundfile as sf

from gavagai.errors import InputError
from gavagai.teacher.dataset import load_dataset, save_dataset
from gavagai.teacher.demos import make_episodes
from gavagai.teacher.spec import parse_spec
from gavagai.teacher.speech import SAMPLE_RATE
from tests.test_cli_run import GOOD


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    import tomllib

    demos, tests = make_episodes(parse_spec(tomllib.loads(GOOD)))
    return save_dataset(demos + tests, tmp_path_factory.mktemp("ds") / "dataset")


@pytest.fixture
def ds(source, tmp_path):
    return shutil.copytree(source, tmp_path / "dataset")


def _manifest(ds):
    return json.loads((ds / "manifest.json").read_text())


def _edit(ds, fn):
    m = _manifest(ds)
    fn(m)
    (ds / "manifest.json").write_text(json.dumps(m))


def _refused(ds, where, field=None, text=None):
    with pytest.raises(InputError) as e:
        load_dataset(ds)
    assert str(where) in str(e.value), e.value
    if field:
        assert e.value.field is not None and field in e.value.field, e.value
    if text:
        assert text in str(e.value), e.value


def test_the_copy_loads(ds):
    assert len(load_dataset(ds)) == len(_manifest(ds)["records"])


def test_manifest_that_is_a_list_or_not_utf8(ds):
    (ds / "manifest.json").write_text("[]")
    _refused(ds, ds / "manifest.json", text="JSON object")
    (ds / "manifest.json").write_bytes(b'{"format": "\xff\xfe"}')
    _refused(ds, ds / "manifest.json", text="UTF-8")


def test_dataset_flag_naming_a_file(ds):
    _refused(ds / "manifest.json", ds / "manifest.json", text="not a folder")


@pytest.mark.parametrize("bad", ["../../../ESCAPED", "a/b", ".hidden", "", "x" * 200, 7])
def test_record_ids_are_safe_names(ds, bad):
    _edit(ds, lambda m: m["records"][0].update(id=bad))
    _refused(ds, ds / "manifest.json", "records[0].id")


@pytest.mark.parametrize("key", ["audio", "path"])
@pytest.mark.parametrize("bad", ["../../etc/passwd.wav", "/etc/x.wav", "audio/../../x.wav"])
def test_files_must_stay_inside_the_folder(ds, key, bad):
    _edit(ds, lambda m: m["records"][0].update({key: bad}))
    _refused(ds, ds / "manifest.json", f"records[0].{key}")


def test_only_test_episodes(ds):
    _edit(ds, lambda m: m.update(records=[r for r in m["records"] if r["role"] == "test"]))
    _refused(ds, ds / "manifest.json", "records", "no demonstration")


def test_record_that_is_not_an_object(ds):
    _edit(ds, lambda m: m["records"].append("d999"))
    _refused(ds, ds / "manifest.json", "records[")


def _demo(ds):
    return next(r for r in _manifest(ds)["records"] if r["role"] == "demo")


def test_stereo_8khz_and_float_wavs_are_converted(ds):
    rec = _demo(ds)
    wav = ds / rec["audio"]
    mono, sr = sf.read(wav, dtype="float32")
    n = round(len(mono) * 8000 / sr)
    stereo = np.stack(
        [np.interp(np.linspace(0, len(mono) - 1, n), np.arange(len(mono)), mono)] * 2, 1
    )
    sf.write(wav, stereo, 8000, subtype="FLOAT")
    ep = next(e for e in load_dataset(ds) if e.id == rec["id"])
    assert ep.sample_rate == SAMPLE_RATE and ep.audio.ndim == 1
    assert abs(len(ep.audio) / SAMPLE_RATE - len(mono) / sr) < 0.01
    assert np.isfinite(ep.audio).all() and np.abs(ep.audio).max() <= 1


def test_truncated_wav_is_refused(ds):
    wav = ds / _demo(ds)["audio"]
    data = wav.read_bytes()
    wav.write_bytes(data[: len(data) // 2])
    _refused(ds, wav)


def test_not_a_wav_is_refused(ds):
    wav = ds / _demo(ds)["audio"]
    wav.write_bytes(b"RIFF....not audio at all")
    _refused(ds, wav, text="cannot read audio")


def test_hand_path_scaled_by_1000_is_refused(ds):
    p = ds / _demo(ds)["path"]
    with np.load(p) as z:
        arrays = dict(z)
    arrays["xy"] = arrays["xy"] * 1000
    np.savez(p, **arrays)
    _refused(ds, p, "xy[", "out of the arm's reach")


def test_nan_in_perceived_arrays_names_the_file(ds):
    p = ds / _demo(ds)["path"]
    with np.load(p) as z:
        arrays = dict(z)
    n = 5
    arrays.update(
        perceived_t=np.arange(n) / 20.0,
        perceived_hand=np.zeros((n, 2)),
        perceived_velocity=np.zeros((n, 2)),
        perceived_object=np.zeros((n, 2)),
    )
    arrays["perceived_hand"][2, 1] = np.nan
    np.savez(p, **arrays)
    _refused(ds, p, "perceived_hand", "NaN")


@pytest.mark.parametrize("t", [[0.0], [0.2, 0.1, 0.0], [0.1, 0.1, 0.1], []])
def test_perceived_times_must_be_a_sampled_movement(ds, t):
    """A body record of one sample (or of times that do not increase) was taken
    as it was, and changed what the learner saw (found by a hostile-user probe)."""
    p = ds / _demo(ds)["path"]
    with np.load(p) as z:
        arrays = dict(z)
    n = len(t)
    arrays.update(
        perceived_t=np.array(t),
        perceived_hand=np.zeros((n, 2)),
        perceived_velocity=np.zeros((n, 2)),
        perceived_object=np.zeros((n, 2)),
    )
    np.savez(p, **arrays)
    _refused(ds, p, "perceived_t", "increasing times")


def test_one_demonstration_is_refused_by_run(ds, tmp_path, capsys):
    """A lesson of one demonstration loads (the studio shows it), but a run needs two
    to compare: one line, exit 2 (it was a traceback from the grouping)."""
    from gavagai.cli import main

    records = _manifest(ds)["records"]
    one = [r for r in records if r["role"] == "demo"][:1] + [
        r for r in records if r["role"] == "test"
    ]
    _edit(ds, lambda m: m.update(records=one))
    spec = tmp_path / "s.toml"
    spec.write_text(GOOD)
    argv = ["run", str(spec), "--dataset", str(ds), "--out", str(tmp_path / "o"), "--no-video"]
    assert main([*argv, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "learning compares at least two" in err, err
    assert not (tmp_path / "o").exists()


def test_pickled_arrays_are_refused(ds):
    p = ds / _demo(ds)["path"]
    np.savez(p, t=np.array([object()], dtype=object), xy=np.zeros((1, 2)))
    _refused(ds, p)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda m: m["records"][0].update(object=[100.0, 100.0]), "records[0].object"),
        (lambda m: m["records"][0].update(start=[100.0, 100.0]), "records[0].start"),
        (lambda m: m["records"][-1].update(start=[100.0, 100.0]), "records[-1].start"),
        (lambda m: m["records"][-1].update(object=[1e308, 0.0]), "records[-1].object"),
        (lambda m: m["records"][0].update(object=[True, 1.5]), "records[0].object"),
        (lambda m: m["records"][0].update(object_contact="no"), "records[0].object_contact"),
        (lambda m: m.update(sample_rate="fast"), "sample_rate"),
    ],
)
def test_impossible_or_mistyped_fields_are_refused_before_any_work(ds, edit, field):
    """Places off the arm's workspace (a test's start used to fail after the demos
    were replayed, naming neither file nor field; 1e308 reached scikit-learn), and
    fields of the wrong type (read as true, as 1, or ignored)."""
    _edit(ds, edit)
    n = len(json.loads((ds / "manifest.json").read_text())["records"])
    _refused(ds, ds / "manifest.json", field.replace("[-1]", f"[{n - 1}]"))


def test_a_sound_shorter_than_one_mfcc_window_is_refused(ds):
    import soundfile as sf

    rec = _manifest(ds)["records"][0]
    sf.write(ds / rec["audio"], np.zeros(10, np.int16), 22050, subtype="PCM_16")
    _refused(ds, ds / rec["audio"], text="at least 25 ms")
