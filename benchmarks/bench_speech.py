"""Speech perception benchmark: speed of MFCC and DTW, and how well words separate.

Prints one JSON object per line:

- ``mfcc``: MFCC extraction time per recording.
- ``dtw``: time per pair of our numba DTW and of ``librosa.sequence.dtw`` on the
  same MFCC sequences, and the largest difference between their distances.
- ``loo_1nn``: leave-one-out 1-NN accuracy over the five experiment words
  (flower, triangle, point, doublevé in French, circle) and noise-only recordings,
  ``--n-per-word`` recordings each, in raw DTW and after projection on 3, 8 and
  16 prototypes fitted on an independent episode of other words (Euclidean 1-NN
  on the kernel features), for one voice and for many voices.

Run: ``python3 benchmarks/bench_speech.py`` (about half a minute on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from gavagai.perception.audio import mfcc
from gavagai.perception.dtw import dtw_distance, pairwise_dtw
from gavagai.perception.projector import PrototypeProjector
from gavagai.teacher.speech import SAMPLE_RATE, Speaker, independent_episode, utterance

WORDS = ("flower", "triangle", "point", {"text": "doublevé", "voice": "fr"}, "circle", "none")


def loo_1nn(distances: np.ndarray, labels: np.ndarray) -> float:
    """Leave-one-out 1-NN accuracy from a square distance matrix."""
    d = distances.astype(float).copy()
    np.fill_diagonal(d, np.inf)
    return float(np.mean(labels[np.argmin(d, axis=1)] == labels))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-per-word", type=int, default=6)
    parser.add_argument("--episode-per-word", type=int, default=4)
    parser.add_argument("--prototypes", type=int, nargs="+", default=[3, 8, 16])
    args = parser.parse_args()

    for many in (False, True):
        rng = np.random.default_rng(args.seed)
        speaker = Speaker(many_voices=many, random_state=args.seed)
        t0 = time.perf_counter()
        waves, labels = [], []
        for k, word in enumerate(WORDS):
            for _ in range(args.n_per_word):
                waves.append(utterance(word, speaker, rng))
                labels.append(k)
        episode = independent_episode(rng, n_per_word=args.episode_per_word, speaker=speaker)
        synth_s = time.perf_counter() - t0
        labels = np.array(labels)

        mfcc(waves[0], SAMPLE_RATE)  # warm up librosa's lazy imports and caches
        t0 = time.perf_counter()
        feats = [mfcc(w, SAMPLE_RATE) for w in waves]
        mfcc_s = (time.perf_counter() - t0) / len(waves)
        episode_feats = [mfcc(w, SAMPLE_RATE) for w in episode]

        if not many:
            print(
                json.dumps(
                    {
                        "bench": "mfcc",
                        "ms_per_recording": round(1e3 * mfcc_s, 3),
                        "mean_frames": round(float(np.mean([f.shape[0] for f in feats])), 1),
                        "mean_seconds": round(
                            float(np.mean([w.size for w in waves])) / SAMPLE_RATE, 3
                        ),
                        "synthesis_and_recording_ms": round(
                            1e3 * synth_s / (len(waves) + len(episode)), 3
                        ),
                    }
                )
            )
            import librosa

            pairs = [(feats[i], feats[j]) for i in range(0, len(feats), 3) for j in range(1, 8)]
            dtw_distance(*pairs[0])
            t0 = time.perf_counter()
            ours = [dtw_distance(a, b) for a, b in pairs]
            ours_s = (time.perf_counter() - t0) / len(pairs)
            t0 = time.perf_counter()
            theirs = []
            for a, b in pairs:
                cost, path = librosa.sequence.dtw(X=a.T, Y=b.T, metric="euclidean")
                theirs.append(cost[-1, -1] / len(path))
            librosa_s = (time.perf_counter() - t0) / len(pairs)
            print(
                json.dumps(
                    {
                        "bench": "dtw",
                        "pairs": len(pairs),
                        "ours_ms_per_pair": round(1e3 * ours_s, 4),
                        "librosa_ms_per_pair": round(1e3 * librosa_s, 4),
                        "max_abs_diff": float(np.max(np.abs(np.subtract(ours, theirs)))),
                    }
                )
            )

        raw = pairwise_dtw(feats)
        result = {
            "bench": "loo_1nn",
            "many_voices": many,
            "n_classes": len(WORDS),
            "n_per_class": args.n_per_word,
            "episode_size": len(episode),
            "raw_dtw": round(loo_1nn(raw, labels), 3),
        }
        for k in args.prototypes:
            proj = PrototypeProjector(n_prototypes=k, random_state=args.seed).fit(episode_feats)
            z = proj.transform(feats)
            dz = np.linalg.norm(z[:, None, :] - z[None, :, :], axis=-1)
            result[f"proj_{k}"] = round(loo_1nn(dz, labels), 3)
            result[f"sigma_{k}"] = round(proj.sigma_, 2)
        print(json.dumps(result))


if __name__ == "__main__":
    main()
