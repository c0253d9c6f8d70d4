"""The teacher's speech (eSpeak NG synthesis, room recording) and MFCC perception."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from gavagai.errors import InputError
from gavagai.perception.audio import mfcc
from gavagai.perception.dtw import pairwise_dtw
from gavagai.teacher.speech import (
    EXPERIMENT_WORDS,
    INDEPENDENT_WORDS,
    SAMPLE_RATE,
    Speaker,
    independent_episode,
    is_silence,
    room_noise,
    synthesize,
    utterance,
)

WORDS = ("flower", "triangle", "circle")


@pytest.fixture(scope="module")
def flower() -> np.ndarray:
    return synthesize("flower")


@pytest.fixture(scope="module")
def recordings() -> dict[str, list[np.ndarray]]:
    """Three recordings of each of three words by one speaker (module cache)."""
    speaker = Speaker(random_state=0)
    rng = np.random.default_rng(1)
    return {w: [utterance(w, speaker, rng) for _ in range(3)] for w in WORDS}


def test_synthesis_is_audible_speech_of_word_length(flower):
    assert flower.dtype == np.float32
    assert flower.ndim == 1
    assert 0.2 < flower.size / SAMPLE_RATE < 1.5
    assert np.max(np.abs(flower)) <= 1.0
    assert np.sqrt(np.mean(flower**2)) > 0.02
    # speech, not a tone: energy comes and goes
    frames = flower[: flower.size // 256 * 256].reshape(-1, 256)
    energy = np.sqrt(np.mean(frames**2, axis=1))
    assert energy.max() > 5 * np.median(energy[:3] + 1e-6)


def test_synthesis_is_a_pure_function_of_its_arguments(flower):
    # eSpeak keeps state in C statics between utterances; saying something else
    # in between must not change the next wave
    synthesize("a rather longer sentence than one word", voice="en+f2", pitch=80)
    again = synthesize("flower")
    np.testing.assert_array_equal(again, flower)


def test_synthesis_parameters_change_the_wave(flower):
    slow = synthesize("flower", rate=100)
    fast = synthesize("flower", rate=300)
    assert slow.size > flower.size > fast.size
    high = synthesize("flower", pitch=90)
    assert high.size != flower.size or not np.array_equal(high, flower)
    assert np.sqrt(np.mean(synthesize("flower", volume=40) ** 2)) < np.sqrt(np.mean(flower**2))


def test_synthesis_is_thread_safe(flower):
    with ThreadPoolExecutor(4) as pool:
        waves = list(pool.map(lambda _: synthesize("flower"), range(6)))
    for w in waves:
        np.testing.assert_array_equal(w, flower)


@pytest.mark.parametrize("voice", ["xx", "en+nosuchvariant", ""])
def test_unknown_voice_is_an_input_error(voice):
    with pytest.raises(InputError, match="voice"):
        synthesize("flower", voice=voice)


def test_bad_parameters_are_input_errors():
    with pytest.raises(InputError, match="rate"):
        synthesize("flower", rate=20)
    with pytest.raises(InputError, match="text"):
        synthesize("  ")


def test_speaker_same_rng_same_wave_and_variation_between_utterances():
    speaker = Speaker()
    a = speaker.say("circle", rng=np.random.default_rng(5))
    b = speaker.say("circle", rng=np.random.default_rng(5))
    c = speaker.say("circle", rng=np.random.default_rng(6))
    np.testing.assert_array_equal(a, b)
    assert a.size != c.size or not np.array_equal(a, c)


def test_many_voices_speaker_varies_the_voice():
    rng = np.random.default_rng(0)
    speaker = Speaker(many_voices=True)
    rms = [np.sqrt(np.mean(speaker.say("point", rng=rng) ** 2)) for _ in range(5)]
    assert len({round(float(r), 5) for r in rms}) == 5


def test_speaker_random_state_makes_the_episode_reproducible():
    s1, s2 = Speaker(random_state=3), Speaker(random_state=3)
    np.testing.assert_array_equal(s1.say("point"), s2.say("point"))
    np.testing.assert_array_equal(s1.record(s1.say("point")), s2.record(s2.say("point")))
    # the speaker's own generator moves on: the next utterance differs
    assert not np.array_equal(s1.say("point"), s2.say("point", rng=3))


@pytest.mark.parametrize("snr", [(15.0, 25.0), 5.0, 30.0])
def test_record_reaches_the_requested_snr(flower, snr):
    speaker = Speaker()
    rec = speaker.record_parts(flower, np.random.default_rng(2), snr_db=snr)
    lo, hi = (snr, snr) if np.isscalar(snr) else snr
    assert lo <= rec.snr_db <= hi
    n = flower.size
    spoken = rec.speech[rec.onset : rec.onset + n].astype(np.float64)
    noise = (rec.wave - rec.speech).astype(np.float64)  # measured from the recording itself
    measured = 10 * np.log10(np.mean(spoken**2) / np.mean(noise**2))
    assert abs(measured - rec.snr_db) < 0.5
    # the utterance is placed with silence before and after, shape unchanged
    np.testing.assert_allclose(spoken / np.max(np.abs(spoken)), flower / np.max(np.abs(flower)))
    assert rec.onset >= 0.1 * SAMPLE_RATE - 1
    assert rec.wave.size - rec.onset - n >= 0.1 * SAMPLE_RATE - 1
    assert np.max(np.abs(rec.wave)) <= 1.0


def test_room_noise_is_deterministic_unit_rms_and_not_white():
    n = SAMPLE_RATE
    a = room_noise(n, np.random.default_rng(4))
    np.testing.assert_array_equal(a, room_noise(n, np.random.default_rng(4)))
    assert not np.array_equal(a, room_noise(n, np.random.default_rng(5)))
    assert abs(np.sqrt(np.mean(a.astype(np.float64) ** 2)) - 1) < 1e-3
    power = np.abs(np.fft.rfft(a)) ** 2
    freqs = np.fft.rfftfreq(n, 1 / SAMPLE_RATE)
    low = power[(freqs > 20) & (freqs < 500)].mean()
    high = power[(freqs > 5000) & (freqs < 10000)].mean()
    assert low > 30 * high  # white noise would give about 1
    hum = power[(freqs > 45) & (freqs < 65)].max()
    assert hum > 20 * np.median(power[(freqs > 45) & (freqs < 65)])
    # no DC drift: below 15 Hz only the hum's leakage remains
    assert power[freqs < 15].mean() < 1e-3 * power[(freqs > 20) & (freqs < 40)].mean()


def test_silence_is_room_noise_of_utterance_length():
    speaker = Speaker()
    quiet = utterance("none", speaker, np.random.default_rng(0))
    assert is_silence(None) and is_silence("None") and not is_silence("flower")
    assert 0.5 < quiet.size / SAMPLE_RATE < 1.6
    spoken = utterance("flower", speaker, np.random.default_rng(0))
    # same noise level as a spoken recording's pauses, far below its speech
    assert np.sqrt(np.mean(quiet**2)) < 0.3 * np.sqrt(np.mean(spoken**2))


def test_word_spec_with_voice():
    speaker = Speaker()
    fr = utterance({"text": "doublevé", "voice": "fr"}, speaker, np.random.default_rng(0))
    en = utterance("doublevé", speaker, np.random.default_rng(0))
    assert fr.size != en.size or not np.array_equal(fr, en)
    with pytest.raises(InputError, match="unknown keys"):
        utterance({"text": "x", "lang": "fr"}, speaker, 0)
    with pytest.raises(InputError, match="voice"):
        utterance({"text": "x", "voice": "nosuchlanguage"}, speaker, 0)
    with pytest.raises(InputError):
        utterance(3, speaker, 0)


def test_independent_episode_says_other_words_and_noise():
    assert not set(INDEPENDENT_WORDS) & set(EXPERIMENT_WORDS)
    episode = independent_episode(np.random.default_rng(0), n_per_word=1, n_silence=2)
    assert len(episode) == len(INDEPENDENT_WORDS) + 2
    again = independent_episode(np.random.default_rng(0), n_per_word=1, n_silence=2)
    for a, b in zip(episode, again, strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(InputError, match="must not say"):
        independent_episode(0, n_per_word=1, words=("apple", "Flower"))


def test_mfcc_shape_and_mean_subtraction(recordings):
    wave = recordings["flower"][0]
    feats = mfcc(wave, SAMPLE_RATE)
    assert feats.shape[1] == 13
    # 10 ms hop: one frame per 220 samples (+1 for centring)
    assert feats.shape[0] == 1 + wave.size // 220
    np.testing.assert_allclose(feats.mean(axis=0), 0.0, atol=1e-9)
    # the coefficients are librosa's, minus their mean (no scaling, no trimming)
    import librosa

    ref = librosa.feature.mfcc(y=wave, sr=SAMPLE_RATE, n_mfcc=13, n_fft=512, hop_length=220).T
    np.testing.assert_allclose(feats, ref - ref.mean(axis=0), rtol=1e-5, atol=1e-3)
    # loudness is removed by the mean subtraction
    np.testing.assert_allclose(mfcc(0.3 * wave, SAMPLE_RATE), feats, atol=1e-3)


def test_same_word_is_closer_than_other_words_in_raw_dtw(recordings):
    feats = [mfcc(w, SAMPLE_RATE) for word in WORDS for w in recordings[word]]
    labels = np.repeat(np.arange(len(WORDS)), 3)
    d = pairwise_dtw(feats)
    np.fill_diagonal(d, np.inf)
    assert np.all(labels[np.argmin(d, axis=1)] == labels)
    same = d[labels[:, None] == labels[None, :]]
    other = d[labels[:, None] != labels[None, :]]
    assert np.mean(same[np.isfinite(same)]) < np.mean(other)
