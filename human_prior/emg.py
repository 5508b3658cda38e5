"""EMG processing: raw signal -> activation ``p`` in [0, 1] (fraction of MVC).

Rectify (after removing the offset), low-pass with a Butterworth filter (a linear envelope), divide
by the envelope of the maximum voluntary contraction. The paper feeds the upper-arm group (biceps
and triceps) to ``A_cc``; :func:`co_contraction` averages the normalised envelopes of a group.
"""

from __future__ import annotations

import numpy as np

from human_prior._validation import as_finite, positive_scalar

DEFAULT_CUTOFF_HZ = 6.0
"""A common linear-envelope cut-off for surface EMG."""


def emg_envelope(
    raw: np.ndarray,
    sampling_rate: float,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    order: int = 4,
    causal: bool = False,
) -> np.ndarray:
    """Linear envelope of a raw EMG signal (last axis is time). ``causal=True`` filters forward
    only (usable online); the default is zero-phase (offline)."""
    raw = as_finite("raw", raw)
    sampling_rate = positive_scalar("sampling_rate", sampling_rate)
    cutoff_hz = positive_scalar("cutoff_hz", cutoff_hz)
    if cutoff_hz >= sampling_rate / 2:
        raise ValueError(
            f"cutoff_hz must be below the Nyquist frequency {sampling_rate / 2} Hz, got {cutoff_hz}"
        )
    if order < 1:
        raise ValueError(f"order must be >= 1, got {order}")
    min_length = 3 * (2 * order + 1)
    if raw.ndim == 0 or raw.shape[-1] < min_length:
        raise ValueError(f"raw must have at least {min_length} samples along its last axis")
    # scipy.signal is imported here, not with the module: it takes about a second, and every
    # process that imports the env (a study's worker, a test) would pay it without filtering EMG.
    from scipy.signal import butter, sosfilt, sosfiltfilt

    sos = butter(order, cutoff_hz, btype="low", fs=sampling_rate, output="sos")
    rectified = np.abs(raw - raw.mean(axis=-1, keepdims=True))
    envelope = sosfilt(sos, rectified) if causal else sosfiltfilt(sos, rectified)
    return np.maximum(envelope, 0.0)


def mvc_level(raw_mvc: np.ndarray, sampling_rate: float, **envelope_options) -> float:
    """Peak envelope of a maximum-voluntary-contraction trial, the normalisation constant."""
    level = float(emg_envelope(raw_mvc, sampling_rate, **envelope_options).max())
    if level <= 0.0:
        raise ValueError("raw_mvc has a zero envelope; it cannot normalise activation")
    return level


def emg_activation(
    raw: np.ndarray, sampling_rate: float, mvc: float, **envelope_options
) -> np.ndarray:
    """Activation as a fraction of MVC, clipped to [0, 1] (an effort above the MVC trial's peak
    counts as full activation)."""
    mvc = positive_scalar("mvc", mvc)
    return np.clip(emg_envelope(raw, sampling_rate, **envelope_options) / mvc, 0.0, 1.0)


def co_contraction(activations: np.ndarray) -> np.ndarray:
    """Co-contraction of an antagonistic group: the mean of its muscles' normalised activations,
    ``(n_muscles, T) -> (T,)``."""
    activations = as_finite("activations", activations)
    if activations.ndim != 2:
        raise ValueError(f"activations must have shape (n_muscles, T), got {activations.shape}")
    return activations.mean(axis=0)
