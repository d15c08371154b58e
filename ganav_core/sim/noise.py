"""Procedural noise fields, all drawn from a caller's numpy Generator (same seed, same field)."""
from __future__ import annotations

import cv2
import numpy as np


def value_noise(rng: np.random.Generator, shape: tuple[int, int], cell: float) -> np.ndarray:
    """Smooth zero-mean noise (std about 1) with features about `cell` pixels wide (bicubic lattice)."""
    rows, cols = shape
    cell = max(1.0, float(cell))
    lattice = rng.standard_normal((int(rows / cell) + 4, int(cols / cell) + 4)).astype(np.float32)
    # Resize the lattice so one lattice step spans `cell` output pixels, then crop.
    big = cv2.resize(
        lattice,
        (int(round(lattice.shape[1] * cell)), int(round(lattice.shape[0] * cell))),
        interpolation=cv2.INTER_CUBIC,
    )
    off = int(cell)
    out = big[off : off + rows, off : off + cols]
    if out.shape != (rows, cols):  # tiny shapes: pad by edge replication
        out = cv2.copyMakeBorder(out, 0, rows - out.shape[0], 0, cols - out.shape[1], cv2.BORDER_REPLICATE)
    return np.ascontiguousarray(out)


def fractal_noise(
    rng: np.random.Generator, shape: tuple[int, int], cell: float, octaves: int = 4, persistence: float = 0.5
) -> np.ndarray:
    """Sum of value-noise octaves (cell, cell/2, ...), normalised to std 1."""
    total = np.zeros(shape, np.float32)
    amplitude, norm = 1.0, 0.0
    for octave in range(octaves):
        size = cell / (2**octave)
        if size < 1.0:
            break
        total += amplitude * value_noise(rng, shape, size)
        norm += amplitude * amplitude
        amplitude *= persistence
    return total / np.float32(np.sqrt(norm) if norm else 1.0)


def tileable_noise(rng: np.random.Generator, size: int, wavelength: float, slope: float = 1.0) -> np.ndarray:
    """Periodic noise on a size x size tile (spectral synthesis), std 1, for wrap-around lookups."""
    freq_y = np.fft.fftfreq(size)[:, None]
    freq_x = np.fft.rfftfreq(size)[None, :]
    radius = np.sqrt(freq_x**2 + freq_y**2) * wavelength
    amplitude = 1.0 / (1.0 + radius**2) ** slope
    amplitude[0, 0] = 0.0
    phase = rng.uniform(0.0, 2 * np.pi, amplitude.shape)
    spectrum = amplitude * np.exp(1j * phase)
    tile = np.fft.irfft2(spectrum, s=(size, size)).astype(np.float32)
    return tile / np.float32(tile.std() + 1e-12)
