"""The standard normal draws of a run: only the samples a tick uses are drawn.

A tick's noise vector has ``noise_size`` entries (every sensor's noise inputs in layout order, then the
plant's noise inputs), but a sensor is sampled only on the ticks it is due (``k % ratio == 0``): the
1 Hz magnetometer and sun sensors of a 10 Hz loop use their entries on one tick in ten. The run's
generator therefore draws, per chunk, one flat stream holding, tick after tick, the entries due on
that tick in vector order (tick-major, so the chunk length does not change the draws). The native
loop scatters the stream into each tick's vector itself; :meth:`NoiseStream.expand` does it in numpy
for the other paths (entries not due are 0: a sensor not due holds its output and never reads them).
"""

from __future__ import annotations

import numpy as np


class NoiseStream:
    """Noise entry ``i`` of tick ``k`` is drawn when ``k % ratio[i] == 0``.

    Parameters
    ----------
    ratio : ``(noise_size,)`` positive integers, the sampling ratio (period / OBC period) of the block
        each noise entry belongs to (1 for the plant's noise inputs).
    """

    def __init__(self, ratio):
        self.ratio = np.asarray(ratio, dtype=np.int64).reshape(-1)
        if np.any(self.ratio < 1):
            raise ValueError(f"NoiseStream: ratios must be positive integers, got {self.ratio.tolist()}")

    @property
    def size(self) -> int:
        """Entries of one tick's noise vector."""
        return int(self.ratio.size)

    def count(self, k0: int, ticks: int) -> int:
        """Draws of ticks ``k0 .. k0 + ticks - 1``."""
        if ticks <= 0 or not self.size:
            return 0
        last = k0 + ticks - 1
        # Multiples of r in [k0, last]: floor(last / r) - ceil(k0 / r) + 1.
        return int(np.sum(last // self.ratio - (-(-k0 // self.ratio)) + 1))

    def draw(self, rng: np.random.Generator, k0: int, ticks: int) -> np.ndarray:
        """The flat stream of ticks ``k0 .. k0 + ticks - 1`` from ``rng`` (standard normals)."""
        return rng.standard_normal(self.count(k0, ticks))

    def due(self, k0: int, ticks: int) -> np.ndarray:
        """``(ticks, noise_size)`` booleans: entry ``i`` is drawn on tick ``k0 + j``."""
        k = k0 + np.arange(ticks, dtype=np.int64)
        return (k[:, None] % self.ratio[None, :]) == 0

    def expand(self, stream: np.ndarray, k0: int, ticks: int) -> np.ndarray:
        """The ``(noise_size, ticks)`` column-major noise of every tick (0 where not drawn)."""
        stream = np.asarray(stream, dtype=np.float64).reshape(-1)
        if stream.size != self.count(k0, ticks):
            raise ValueError(
                f"NoiseStream.expand: {stream.size} draws, ticks {k0}..{k0 + ticks - 1} need {self.count(k0, ticks)}"
            )
        full = np.zeros((ticks, self.size))
        full[self.due(k0, ticks)] = stream  # row-major: tick after tick, entries in vector order
        return full.T
