"""The teacher's voice: words synthesised with eSpeak NG and recorded in a noisy room.

The paper's teacher speaks real words to the learner; here the words come from
eSpeak NG (the library and voice data shipped in the ``espeakng-loader`` wheel),
driven through ``ctypes`` in synchronous mode so that every sample comes back to
Python through a callback, at 22,050 Hz, 16 bit.

eSpeak NG keeps part of its synthesis state in C statics that survive from one
utterance to the next (the phase of the pitch "flutter" table, the automatic gain,
the glottal cycle counter), so the same text said twice in one process gives two
slightly different waves (measured: lengths differ by a few samples, samples from
about 90 ms on). A reproducible teacher needs a pure function of (text, voice,
parameters), so :func:`synthesize` loads a private copy of the library, says one
utterance and unloads it again: the statics start from their initial values every
time. Loading and initialising costs about 1 ms; a word costs 3-5 ms in all.

The variation between utterances that a human teacher has (speaking rate, pitch,
pitch range, loudness, and for :class:`Speaker` with ``many_voices`` the voice
itself) is drawn from a NumPy generator, and :meth:`Speaker.record` places the
utterance in room noise at a given signal-to-noise ratio, so that everything the
learner hears is deterministic given the seed.
"""

from __future__ import annotations

import _ctypes
import atexit
import ctypes
import functools
import os
import re
import shutil
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gavagai.errors import InputError
from gavagai.io import deferred_interrupts

__all__ = [
    "EXPERIMENT_WORDS",
    "INDEPENDENT_WORDS",
    "SAMPLE_RATE",
    "VOICE_VARIANTS",
    "Recording",
    "Speaker",
    "independent_episode",
    "is_silence",
    "room_noise",
    "synthesize",
    "utterance",
    "voice_names",
    "voice_problem",
]

SAMPLE_RATE = 22050
"""Output rate of eSpeak NG's synthesiser (Hz); :func:`synthesize` checks it."""

VOICE_VARIANTS = tuple(f"m{i}" for i in range(1, 8)) + tuple(f"f{i}" for i in range(1, 5))
"""eSpeak NG voice variants a ``many_voices`` speaker picks from (male 1-7, female 1-4)."""

EXPERIMENT_WORDS = ("flower", "triangle", "point", "doublevé", "dubleve", "circle", "square")
"""Words the experiments use; :func:`independent_episode` must never say them."""

INDEPENDENT_WORDS = (
    "apple",
    "water",
    "table",
    "window",
    "yellow",
    "music",
    "garden",
    "little",
    "morning",
    "kitchen",
    "paper",
    "happy",
)
"""Everyday words for the independent episode that the speech prototypes are fitted on."""

SILENCE_WORDS = ("none", "")
"""Word specs that mean the teacher says nothing (room noise only)."""

# eSpeak NG API constants (speak_lib.h, version 1.52).
_AUDIO_OUTPUT_SYNCHRONOUS = 2
_INITIALIZE_DONT_EXIT = 0x8000
_POS_CHARACTER = 1
_CHARS_UTF8 = 1
_PHONEMES = 0x100  # allow [[...]] phoneme mnemonics inside the text
_EE_OK = 0
_PARAM_RATE, _PARAM_VOLUME, _PARAM_PITCH, _PARAM_RANGE = 1, 2, 3, 4
_LIMITS = {"rate": (80, 450), "pitch": (0, 100), "volume": (0, 200), "range_": (0, 100)}

# Typical RMS of a synthesised word at volume 100 (measured over the eleven
# variants and the default voice, 0.08-0.12); it sets the level of the room noise
# when the teacher is silent, so that "none" recordings have the noise level of
# the spoken ones.
_TYPICAL_SPEECH_RMS = 0.1

_SynthCallback = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.c_void_p
)

_lock = threading.Lock()
_chunks: list[np.ndarray] = []
_private: dict[str, str] = {}


def _reset_after_fork() -> None:
    # A child forked while another thread held the lock would otherwise deadlock.
    global _lock
    _lock = threading.Lock()


os.register_at_fork(after_in_child=_reset_after_fork)


def _on_samples(wav, n_samples, _events) -> int:
    if wav and n_samples > 0:
        _chunks.append(np.ctypeslib.as_array(wav, shape=(n_samples,)).copy())
    return 0  # 0 = go on synthesising


_callback = _SynthCallback(_on_samples)


def _private_folder() -> str:
    """A temporary folder named after this process; those of dead processes are removed.

    ``atexit`` removes ours on a normal exit, SIGINT or SIGTERM; after a SIGKILL
    the next process that speaks cleans up.
    """
    from gavagai.io import process_alive

    base = Path(tempfile.gettempdir())
    for old in base.glob("gavagai-espeak-*-*"):
        pid = old.name.split("-")[2]
        if pid.isdigit() and old.is_dir() and not process_alive(int(pid)):
            shutil.rmtree(old, ignore_errors=True)
    return tempfile.mkdtemp(prefix=f"gavagai-espeak-{os.getpid()}-")


def _library_paths() -> tuple[str, str]:
    """Private copy of libespeak-ng and the voice data path (made once, lazily).

    A private file name gives this module its own instance of the library even if
    another part of the process has loaded the wheel's copy, so unloading really
    resets the C statics.
    """
    if not _private or not Path(_private["lib"]).is_file():
        try:
            import espeakng_loader
        except ImportError as exc:  # pragma: no cover - dependency is declared
            raise RuntimeError("speech synthesis needs the 'espeakng-loader' wheel") from exc
        data = espeakng_loader.get_data_path()
        folder = _private_folder()
        lib = str(Path(folder) / "libespeak-ng-gavagai.so")
        shutil.copyfile(espeakng_loader.get_library_path(), lib)
        owner = os.getpid()
        atexit.register(lambda: os.getpid() == owner and shutil.rmtree(folder, True))
        _private.update(lib=lib, data=data)
    return _private["lib"], _private["data"]


@functools.lru_cache(maxsize=1)
def voice_names() -> frozenset[str]:
    """The voice names eSpeak NG's data defines, lower case: file names and languages.

    These are the "File" and "Language" columns of ``espeak-ng --voices`` (``en``,
    ``en-us``, ``fr``, ``piqd``, ...). A voice's descriptive name ("English (Great
    Britain)", "Klingon") is not among them: eSpeak NG matches those loosely, so
    ``"klingon"`` would silently pick the ``piqd`` voice, which reads Latin text as
    noise.
    """
    import espeakng_loader

    names = set()
    for f in (Path(espeakng_loader.get_data_path()) / "lang").rglob("*"):
        if not f.is_file():
            continue
        names.add(f.name.lower())
        for line in f.read_text("utf-8", errors="replace").splitlines():
            key, _, rest = line.partition(" ")
            if key == "language" and rest.split():
                names.add(rest.split()[0].lower())
    return frozenset(names)


def voice_problem(voice: str) -> str | None:
    """Why eSpeak NG cannot speak with ``voice`` (``"fr"``, ``"en+m3"``), or None."""
    if not isinstance(voice, str) or not voice or "\0" in voice:
        return f"not a voice name: {voice!r}"
    language, _, variant = voice.partition("+")
    if language.lower() not in voice_names():
        return (
            f"eSpeak NG has no voice {language!r} (voices are language codes or voice "
            "file names such as en, en-us, fr, de; `espeak-ng --voices` lists them)"
        )
    if variant and not re.fullmatch(r"[A-Za-z0-9_-]+", variant):
        return f"not a voice variant name: {variant!r} (letters, digits, - and _ only)"
    if variant and variant not in VOICE_VARIANTS and not _variant_file(variant):
        return f"unknown eSpeak NG voice variant {variant!r} (e.g. {', '.join(VOICE_VARIANTS[:3])})"
    return None


def _variant_file(variant: str) -> bool:
    import espeakng_loader

    return (Path(espeakng_loader.get_data_path()) / "voices" / "!v" / variant).is_file()


def _check_voice(voice: str, data: str) -> None:
    """Raise :class:`InputError` for a voice eSpeak NG would silently ignore."""
    if not voice or "\0" in voice:
        raise InputError(None, "voice", f"not a voice name: {voice!r}")
    problem = voice_problem(voice)
    if problem is not None:
        raise InputError(None, "voice", problem)
    _, _, variant = voice.partition("+")
    if variant and not (Path(data) / "voices" / "!v" / variant).is_file():
        raise InputError(
            None,
            "voice",
            f"unknown eSpeak NG voice variant {variant!r} in {voice!r} "
            f"(e.g. {', '.join(VOICE_VARIANTS[:3])}, ...)",
        )


def synthesize(
    text: str,
    *,
    voice: str = "en",
    rate: int = 170,
    pitch: int = 50,
    volume: int = 100,
    range_: int = 50,
) -> np.ndarray:
    """Say ``text`` with eSpeak NG and return the clean wave.

    Parameters
    ----------
    text : str
        What to say; eSpeak NG's ``[[...]]`` phoneme mnemonics are allowed.
    voice : str
        eSpeak NG voice, a language (``"en"``, ``"fr"``) optionally with a variant
        (``"en+m3"``).
    rate : int
        Words per minute, 80-450.
    pitch, range_ : int
        Base pitch and pitch range, 0-100 (50 is the voice's own).
    volume : int
        Loudness, 0-200 (100 is normal).

    Returns
    -------
    numpy.ndarray
        float32 mono wave in [-1, 1] at :data:`SAMPLE_RATE`; the same arguments
        always give the same wave.

    Raises
    ------
    InputError
        Empty text, unknown voice, or a parameter outside eSpeak NG's range.
    """
    params = _checked_params(text, rate=rate, pitch=pitch, volume=volume, range_=range_)
    lib_path, data = _library_paths()
    _check_voice(voice, data)
    with _lock:
        lib = ctypes.CDLL(lib_path, mode=os.RTLD_LOCAL)
        try:
            _declare(lib)
            samples = _say(lib, data, voice, text, params)
        finally:
            lib.espeak_Terminate()
            handle = lib._handle
            del lib
            _ctypes.dlclose(handle)
    return (samples.astype(np.float32) / 32768.0).astype(np.float32)


def _checked_params(text: str, **params: int) -> dict[str, int]:
    """The synthesis parameters, each checked against eSpeak NG's range."""
    if not isinstance(text, str) or not text.strip():
        raise InputError(None, "text", f"nothing to say: {text!r}")
    for name, value in params.items():
        lo, hi = _LIMITS[name]
        if not lo <= int(value) <= hi:
            raise InputError(None, name, f"{value} is outside eSpeak NG's range {lo}-{hi}")
    return {k: int(v) for k, v in params.items()}


def _declare(lib) -> None:
    """The ctypes signatures of the eSpeak NG calls used (wrong widths crash)."""
    lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
    lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
    lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.espeak_ng_SetRandSeed.argtypes = [ctypes.c_long]
    lib.espeak_Synth.argtypes = [
        ctypes.c_void_p,
        ctypes.c_size_t,
        ctypes.c_uint,
        ctypes.c_int,
        ctypes.c_uint,
        ctypes.c_uint,
        ctypes.c_void_p,
        ctypes.c_void_p,
    ]


def _say(lib, data: str, voice: str, text: str, params: dict[str, int]) -> np.ndarray:
    """One synthesis with a freshly loaded library: int16 samples."""
    sr = lib.espeak_Initialize(_AUDIO_OUTPUT_SYNCHRONOUS, 0, data.encode(), _INITIALIZE_DONT_EXIT)
    if sr != SAMPLE_RATE:
        raise RuntimeError(f"eSpeak NG initialisation failed (returned {sr})")
    lib.espeak_ng_SetRandSeed(0)
    lib.espeak_SetSynthCallback(_callback)
    if lib.espeak_SetVoiceByName(voice.encode("utf-8")) != _EE_OK:
        raise InputError(None, "voice", f"eSpeak NG has no voice {voice!r}")
    codes = {"rate": _PARAM_RATE, "pitch": _PARAM_PITCH, "volume": _PARAM_VOLUME}
    codes["range_"] = _PARAM_RANGE
    for name, code in codes.items():
        lib.espeak_SetParameter(code, params[name], 0)
    encoded = text.encode("utf-8") + b"\0"
    _chunks.clear()
    with deferred_interrupts():  # the synth calls back into Python (ctypes)
        status = lib.espeak_Synth(
            encoded, len(encoded), 0, _POS_CHARACTER, 0, _CHARS_UTF8 | _PHONEMES, None, None
        )
        lib.espeak_Synchronize()
    if status != _EE_OK:
        raise RuntimeError(f"eSpeak NG could not say {text!r} (status {status})")
    samples = np.concatenate(_chunks) if _chunks else np.zeros(0, np.int16)
    _chunks.clear()
    return samples


def room_noise(n_samples: int, rng: np.random.Generator) -> np.ndarray:
    """Stationary room noise of unit RMS: pink and brown noise plus mains hum.

    White noise would be an unrealistically easy background for MFCCs: a room
    has most of its noise energy at low frequencies (ventilation rumble, 1/f and
    1/f^2 spectra) and a mains hum at 50 Hz with a few harmonics. The spectrum
    is shaped in the frequency domain and everything below 20 Hz is removed (a
    microphone does not record DC drift).

    Parameters
    ----------
    n_samples : int
        Length of the noise at :data:`SAMPLE_RATE`.
    rng : numpy.random.Generator
        Source of randomness; the same state gives the same noise.

    Returns
    -------
    numpy.ndarray
        float32 noise with RMS 1.
    """
    n = int(n_samples)
    if n <= 0:
        return np.zeros(0, np.float32)
    freqs = np.fft.rfftfreq(n, 1.0 / SAMPLE_RATE)
    spectrum = rng.standard_normal(freqs.size) + 1j * rng.standard_normal(freqs.size)
    f = np.maximum(freqs, 20.0)
    pink_weight = rng.uniform(0.6, 1.0)
    shape = pink_weight / np.sqrt(f / 20.0) + (1.0 - pink_weight) * 2.0 / (f / 20.0)
    shape[freqs < 20.0] = 0.0
    colored = np.fft.irfft(spectrum * shape, n)
    colored /= max(float(np.sqrt(np.mean(colored**2))), 1e-12)
    t = np.arange(n) / SAMPLE_RATE
    mains = rng.choice([50.0, 60.0]) * rng.uniform(0.995, 1.005)
    hum = sum(
        amp * np.sin(2 * np.pi * k * mains * t + rng.uniform(0, 2 * np.pi))
        for k, amp in ((1, 1.0), (2, 0.5), (3, 0.25))
    )
    hum_level = rng.uniform(0.2, 0.4)
    hum /= np.sqrt(np.mean(hum**2)) if n > 1 else 1.0
    noise = colored + hum_level * hum
    return (noise / max(float(np.sqrt(np.mean(noise**2))), 1e-12)).astype(np.float32)


@dataclass(frozen=True)
class Recording:
    """A recording and its known parts (``wave = speech + noise``)."""

    wave: np.ndarray
    speech: np.ndarray
    noise: np.ndarray
    snr_db: float
    onset: int
    """Sample at which the utterance starts (0 for a silent recording)."""


def _draw(rng: np.random.Generator, value: float | tuple[float, float]) -> float:
    if np.isscalar(value):
        return float(value)
    lo, hi = value
    if lo > hi:
        raise InputError(None, "snr_db", f"empty range {value}")
    return float(rng.uniform(lo, hi))


class Speaker:
    """One teacher: a voice with the natural variation of a human between utterances.

    Parameters
    ----------
    many_voices : bool
        If true, every utterance picks one of eSpeak NG's variants
        (:data:`VOICE_VARIANTS`) of the word's language, as if several people
        taught; otherwise one voice says everything.
    random_state : int, numpy.random.Generator or None
        Default source of randomness when a method gets no ``rng``.
    rate, pitch, range_, volume : int
        The speaker's own mean speaking rate (words per minute), pitch, pitch range
        and loudness (eSpeak NG units).
    rate_jitter : float
        Relative standard deviation of the rate between utterances (log-normal).
    pitch_jitter, range_jitter : float
        Standard deviation of pitch and pitch range between utterances.
    volume_jitter : float
        Relative standard deviation of loudness between utterances (log-normal).
    silence_s : tuple of float
        Range of the silence before and after an utterance in :meth:`record`.

    Notes
    -----
    The default variation (rate +-8 %, pitch +-5, range +-8, loudness +-15 %) makes
    repetitions of a word audibly different without changing the word, as a person
    saying it four times would.
    """

    def __init__(  # noqa: PLR0913 (teacher parameters)
        self,
        many_voices: bool = False,
        random_state=None,
        *,
        rate: int = 170,
        pitch: int = 50,
        range_: int = 50,
        volume: int = 100,
        rate_jitter: float = 0.08,
        pitch_jitter: float = 5.0,
        range_jitter: float = 8.0,
        volume_jitter: float = 0.15,
        silence_s: tuple[float, float] = (0.1, 0.4),
    ) -> None:
        self.many_voices = many_voices
        self.random_state = random_state
        self.rate = rate
        self.pitch = pitch
        self.range_ = range_
        self.volume = volume
        self.rate_jitter = rate_jitter
        self.pitch_jitter = pitch_jitter
        self.range_jitter = range_jitter
        self.volume_jitter = volume_jitter
        self.silence_s = silence_s
        self._rng = np.random.default_rng(random_state)

    def _rng_or_own(self, rng) -> np.random.Generator:
        return self._rng if rng is None else np.random.default_rng(rng)

    def say(self, text: str, voice: str | None = None, rng=None) -> np.ndarray:
        """One utterance of ``text`` with this utterance's rate, pitch, range and loudness.

        ``voice`` is the language (default ``"en"``); a ``many_voices`` speaker adds
        a random variant unless ``voice`` already names one (``"en+f2"``).
        Returns the clean wave (see :func:`synthesize`).
        """
        rng = self._rng_or_own(rng)
        voice = "en" if voice is None else voice
        variant = VOICE_VARIANTS[int(rng.integers(len(VOICE_VARIANTS)))]
        if self.many_voices and "+" not in voice:
            voice = f"{voice}+{variant}"
        rate = self.rate * np.exp(self.rate_jitter * rng.standard_normal())
        pitch = self.pitch + self.pitch_jitter * rng.standard_normal()
        range_ = self.range_ + self.range_jitter * rng.standard_normal()
        volume = self.volume * np.exp(self.volume_jitter * rng.standard_normal())
        return synthesize(
            text,
            voice=voice,
            rate=int(np.clip(round(rate), *_LIMITS["rate"])),
            pitch=int(np.clip(round(pitch), *_LIMITS["pitch"])),
            range_=int(np.clip(round(range_), *_LIMITS["range_"])),
            volume=int(np.clip(round(volume), *_LIMITS["volume"])),
        )

    def record_parts(
        self, wave: np.ndarray | None, rng=None, snr_db: float | tuple[float, float] = (15, 25)
    ) -> Recording:
        """Record ``wave`` in room noise and return the recording with its parts.

        The utterance gets silence of a random length (``silence_s``) before and
        after it, and room noise is added so that
        ``10 log10(mean(wave**2) / mean(noise**2)) == snr_db`` (signal power over
        the utterance, noise power over the stationary recording). ``snr_db`` is a
        number or a range drawn uniformly. If the mix would clip, speech and noise
        are scaled down together (the SNR stays). ``wave=None`` records the teacher
        saying nothing: noise alone, with the noise level and length of a typical
        spoken word.
        """
        rng = self._rng_or_own(rng)
        snr = _draw(rng, snr_db)
        lead = round(rng.uniform(*self.silence_s) * SAMPLE_RATE)
        trail = round(rng.uniform(*self.silence_s) * SAMPLE_RATE)
        if wave is None:
            length = round(rng.uniform(0.35, 0.7) * SAMPLE_RATE)
            signal_rms = _TYPICAL_SPEECH_RMS
            wave = np.zeros(length, np.float32)
        else:
            wave = np.asarray(wave, dtype=np.float32).ravel()
            signal_rms = float(np.sqrt(np.mean(wave.astype(np.float64) ** 2))) if wave.size else 0
            if signal_rms == 0.0:
                raise InputError(None, "wave", "the utterance is silent; pass None for silence")
        n = lead + wave.size + trail
        speech = np.zeros(n, np.float64)
        speech[lead : lead + wave.size] = wave
        noise = room_noise(n, rng).astype(np.float64) * signal_rms * 10.0 ** (-snr / 20.0)
        mix = speech + noise
        peak = float(np.max(np.abs(mix)))
        scale = 0.99 / peak if peak > 0.99 else 1.0
        return Recording(
            wave=(mix * scale).astype(np.float32),
            speech=(speech * scale).astype(np.float32),
            noise=(noise * scale).astype(np.float32),
            snr_db=snr,
            onset=lead,
        )

    def record(
        self, wave: np.ndarray | None, rng=None, snr_db: float | tuple[float, float] = (15, 25)
    ) -> np.ndarray:
        """The recording of :meth:`record_parts`: what the learner's microphone hears."""
        return self.record_parts(wave, rng, snr_db).wave

    def silence(self, rng=None, snr_db: float | tuple[float, float] = (15, 25)) -> np.ndarray:
        """A recording of the teacher saying nothing: room noise of utterance length."""
        return self.record(None, rng, snr_db)


def is_silence(spec) -> bool:
    """True for a word spec that means the teacher says nothing (``None``, ``"none"``, ``""``)."""
    return spec is None or (isinstance(spec, str) and spec.strip().lower() in SILENCE_WORDS)


def _parse_spec(spec) -> tuple[str, str]:
    if isinstance(spec, str):
        return spec, "en"
    if isinstance(spec, dict):
        unknown = set(spec) - {"text", "voice"}
        if unknown:
            raise InputError(None, "word", f"unknown keys {sorted(unknown)} (use text, voice)")
        if not isinstance(spec.get("text"), str) or not spec["text"].strip():
            raise InputError(None, "word.text", f"a word needs a text, got {spec!r}")
        voice = spec.get("voice", "en")
        if not isinstance(voice, str):
            raise InputError(None, "word.voice", f"not a voice name: {voice!r}")
        return spec["text"], voice
    raise InputError(None, "word", f"a word is a string or {{text, voice}}, got {spec!r}")


def utterance(
    spec: str | dict | None,
    speaker: Speaker,
    rng,
    snr_db: float | tuple[float, float] = (15, 25),
) -> np.ndarray:
    """The recording of one demonstration's word, as the learner hears it.

    Parameters
    ----------
    spec : str, dict or None
        A word (``"flower"``), a word with its voice
        (``{"text": "doublevé", "voice": "fr"}``: eSpeak NG only pronounces the
        paper's "dubleve" right that way), or silence (``None``, ``"none"``).
    speaker : Speaker
        Who says it.
    rng : numpy.random.Generator, seed or None
        Variation of this utterance and its recording (None: the speaker's own
        generator).
    snr_db : float or (float, float)
        Signal-to-noise ratio of the recording, or a range to draw it from.

    Returns
    -------
    numpy.ndarray
        float32 recording at :data:`SAMPLE_RATE`.
    """
    rng = speaker._rng_or_own(rng)
    if is_silence(spec):
        return speaker.silence(rng, snr_db)
    text, voice = _parse_spec(spec)
    return speaker.record(speaker.say(text, voice, rng), rng, snr_db)


def independent_episode(
    rng,
    n_per_word: int = 4,
    speaker: Speaker | None = None,
    words: tuple[str, ...] = INDEPENDENT_WORDS,
    n_silence: int | None = None,
    snr_db: float | tuple[float, float] = (15, 25),
) -> list[np.ndarray]:
    """Recordings of other words than the experiment's, to fit speech prototypes on.

    The paper fits the projector's prototypes on an independent episode so that the
    learner's feature space is not tuned to the words it later has to tell apart.
    The episode has ``n_per_word`` utterances of each of ``words`` (twelve everyday
    words by default) and ``n_silence`` noise-only recordings (default
    ``n_per_word``), said by ``speaker`` (default: ``Speaker()``) in the order
    word by word, silences last.

    Raises
    ------
    InputError
        If ``words`` contains one of :data:`EXPERIMENT_WORDS`.
    """
    speaker = Speaker() if speaker is None else speaker
    rng = speaker._rng_or_own(rng)
    clash = sorted({w.lower() for w in words} & set(EXPERIMENT_WORDS))
    if clash:
        raise InputError(None, "words", f"the independent episode must not say {clash}")
    n_silence = n_per_word if n_silence is None else n_silence
    waves = [utterance(w, speaker, rng, snr_db) for w in words for _ in range(n_per_word)]
    waves += [utterance(None, speaker, rng, snr_db) for _ in range(n_silence)]
    return waves
