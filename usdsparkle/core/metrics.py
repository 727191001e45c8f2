"""Image error metrics, one definition each, shared by the tests, `stability`, `bench` and the
figure scripts (numpy only: no pxr, no moderngl).

Every relative figure is taken against at least ERROR_FLOOR of mean radiance per pixel, so an
answer that is ~0 (a near-black reference) does not divide by ~0."""
from __future__ import annotations

import numpy as np

# Radiance below this mean level (per pixel, linear) is invisible.
ERROR_FLOOR = 1e-3


def relative_l1(image: np.ndarray, reference: np.ndarray) -> float:
    """sum |image - reference| / sum |reference|, the denominator floored at ERROR_FLOOR per
    pixel."""
    reference = np.asarray(reference, np.float64)
    pixels = reference.shape[0] * reference.shape[1]
    denom = max(float(np.abs(reference).sum()), ERROR_FLOOR * pixels)
    return float(np.abs(np.asarray(image, np.float64) - reference).sum() / denom)


def relative_rmse(image: np.ndarray, reference: np.ndarray) -> float:
    """sqrt(mean((image - reference)^2)) / sqrt(mean(reference^2)) over all pixels and channels,
    the denominator floored at ERROR_FLOOR. The bench's error-against-time figure."""
    image = np.asarray(image, np.float64)
    reference = np.asarray(reference, np.float64)
    if image.shape != reference.shape:
        raise ValueError(f"image {image.shape} and reference {reference.shape} differ in shape")
    rms_ref = float(np.sqrt(np.mean(reference * reference)))
    return float(np.sqrt(np.mean((image - reference) ** 2))) / max(rms_ref, ERROR_FLOOR)


def relative_mean_difference(image: np.ndarray, reference: np.ndarray) -> float:
    """|mean(image) - mean(reference)| / mean(reference), floored like relative_l1."""
    reference = np.asarray(reference, np.float64)
    denom = max(float(np.abs(reference).mean()), ERROR_FLOOR)
    return float(abs(np.asarray(image, np.float64).mean() - reference.mean()) / denom)


def mean_difference_z(image: np.ndarray, reference: np.ndarray) -> float:
    """|mean(image) - mean(reference)| in standard errors of the difference of two means of
    per-pixel values (where each pixel is float32 noise by design, so independent draws)."""
    a = np.asarray(image, np.float64).mean(axis=-1).ravel()
    b = np.asarray(reference, np.float64).mean(axis=-1).ravel()
    se = np.sqrt(a.var() / a.size + b.var() / b.size)
    diff = abs(a.mean() - b.mean())
    return float(diff / se) if se > 0 else (0.0 if diff == 0 else float("inf"))


def onoff_disagreement(image: np.ndarray, reference: np.ndarray, threshold: float = 1e-6) -> float:
    """Fraction of pixels where one image sparkles and the other does not."""
    return float(np.mean((np.asarray(image).max(axis=-1) > threshold)
                         != (np.asarray(reference).max(axis=-1) > threshold)))
