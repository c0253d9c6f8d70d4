"""What the learner's ear makes of a speech wave: a sequence of MFCC frames.

The paper turns each speech wave into MFCC vectors and compares utterances by
DTW over them. The settings here were measured best for that (see the project's
reference notes): 13 coefficients, the per-utterance mean of every coefficient
subtracted (cepstral mean subtraction: it removes the recording's loudness and
the room's and microphone's fixed colouring, which say nothing about the word),
and no variance normalisation, no silence trimming and no deltas, all of which
made 1-NN under DTW worse.
"""

from __future__ import annotations

import numpy as np

__all__ = ["N_MFCC", "mfcc"]

N_MFCC = 13


def mfcc(
    wave: np.ndarray,
    sr: int,
    *,
    n_mfcc: int = N_MFCC,
    n_fft: int = 512,
    hop_length: int = 220,
) -> np.ndarray:
    """MFCC frames of a wave with per-utterance mean subtraction.

    Parameters
    ----------
    wave : numpy.ndarray
        Mono wave (any float scale).
    sr : int
        Its sample rate in Hz.
    n_mfcc : int
        Number of coefficients (13: the envelope, not the pitch harmonics).
    n_fft, hop_length : int
        STFT window and hop in samples: 23 ms and 10 ms at 22,050 Hz, the usual
        speech framing. librosa's defaults (93 ms, 23 ms) blur the short
        consonants: leave-one-out 1-NN on 3 prototypes fell from 0.785 to 0.646
        (one voice, mean of seeds 0-3, the words of benchmarks/bench_speech.py);
        with many voices both give about 0.61.

    Returns
    -------
    numpy.ndarray
        Shape (T, n_mfcc), one row per frame, every column with mean zero.
    """
    import librosa

    y = np.asarray(wave, dtype=np.float32).ravel()
    if y.size == 0:
        raise ValueError("cannot take MFCCs of an empty wave")
    if not np.all(np.isfinite(y)):
        raise ValueError("the wave contains NaN or infinite values")
    feats = librosa.feature.mfcc(
        y=y, sr=sr, n_mfcc=n_mfcc, n_fft=n_fft, hop_length=hop_length
    ).T.astype(np.float64)
    return np.ascontiguousarray(feats - feats.mean(axis=0, keepdims=True))
