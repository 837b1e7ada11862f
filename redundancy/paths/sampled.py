"""A path given by samples: times and positions, from a CSV file or arrays.

The reference between and at the samples is the **clamped cubic spline**
through them: twice continuously differentiable, its velocity zero at the
first and last sample (every path of the toolkit starts and ends at rest). Its
velocity [m/s] and acceleration [m/s^2] are the spline's first and second
derivatives (a smooth differentiation: no finite differences of the samples).

Samples too rough to differentiate are refused: the spline's acceleration is
compared with that of the spline through every other sample (the first and
last kept), and the two must agree within :data:`SMOOTH_TOLERANCE` of the peak
acceleration (plus :data:`SMOOTH_FLOOR`) at every sample. Noise, a corner, or a
start or end that is not at rest fail it, since none has an acceleration the
sampling resolves.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path as FilePath

import numpy as np

from ..exceptions import InvalidInput
from .base import Path

#: Fewest samples: the smoothness check halves them.
MIN_SAMPLES = 5
#: Most samples a file may hold.
MAX_SAMPLES = 1_000_000
#: Allowed difference of the two splines' accelerations, as a fraction of the peak.
SMOOTH_TOLERANCE = 0.1
#: Allowed difference [m/s^2] on top of it, for paths that barely accelerate.
SMOOTH_FLOOR = 0.01


def knot_slopes(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The velocities at the knots of the clamped cubic spline (zero at both ends).

    The C2 conditions at the interior knots are a tridiagonal system, solved by the
    Thomas algorithm: ``h_i m_(i-1) + 2 (h_(i-1) + h_i) m_i + h_(i-1) m_(i+1) =
    3 (h_i d_(i-1) + h_(i-1) d_i)``, with ``d_i`` the secant slopes.
    """
    h = np.diff(t)
    d = np.diff(x, axis=0) / h[:, None]
    m = np.zeros_like(x)
    n = len(t) - 2  # interior knots
    if n == 0:
        return m
    lower, diag, upper = h[1:], 2 * (h[:-1] + h[1:]), h[:-1].copy()
    rhs = 3 * (h[1:, None] * d[:-1] + h[:-1, None] * d[1:])
    for i in range(1, n):  # forward sweep
        w = lower[i] / diag[i - 1]
        diag[i] -= w * upper[i - 1]
        rhs[i] -= w * rhs[i - 1]
    m[n] = rhs[n - 1] / diag[n - 1]
    for i in range(n - 2, -1, -1):
        m[i + 1] = (rhs[i] - upper[i] * m[i + 2]) / diag[i]
    return m


def spline_values(t: np.ndarray, x: np.ndarray, m: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Position, velocity and acceleration of the cubic Hermite spline (knots ``t``, values
    ``x``, slopes ``m``) at ``times``, held at rest outside the knots: shape (len, 3, p)."""
    times = np.clip(times, t[0], t[-1])
    i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    u = (times - t[i])[:, None] / h
    x0, x1, m0, m1 = x[i], x[i + 1], m[i] * h, m[i + 1] * h
    out = np.empty((len(times), 3, x.shape[1]))
    out[:, 0] = (
        (2 * u**3 - 3 * u**2 + 1) * x0
        + (u**3 - 2 * u**2 + u) * m0
        + (-2 * u**3 + 3 * u**2) * x1
        + (u**3 - u**2) * m1
    )
    out[:, 1] = (
        (6 * u**2 - 6 * u) * x0
        + (3 * u**2 - 4 * u + 1) * m0
        + (-6 * u**2 + 6 * u) * x1
        + (3 * u**2 - 2 * u) * m1
    ) / h
    out[:, 2] = ((12 * u - 6) * x0 + (6 * u - 4) * m0 + (6 - 12 * u) * x1 + (6 * u - 2) * m1) / (
        h * h
    )
    return out


@dataclass(frozen=True, eq=False)  # arrays: equal when the same object, hashable as such
class SampledPath(Path):
    """The clamped cubic spline through samples ``(times[k], positions[k])``.

    Args:
        times: Sample times [s], strictly increasing; shifted so that the first is 0.
        positions: Positions [m], shape (len(times), p), p = 2 or 3.
        source: Where the samples came from (a file name), for messages.

    Raises:
        InvalidInput: On fewer than 5 samples, times that do not increase, values that are
            not finite, or samples not smooth enough to differentiate.
    """

    times: np.ndarray
    positions: np.ndarray
    source: str = field(default="", compare=False)
    kind = "samples"

    def __post_init__(self) -> None:
        where = f"the samples{f' of {self.source}' if self.source else ''}"
        t = np.asarray(self.times, dtype=float)
        x = np.asarray(self.positions, dtype=float)
        if t.ndim != 1 or x.ndim != 2 or len(x) != len(t) or x.shape[1] not in (2, 3):
            raise InvalidInput(
                f"{where}: give times (k,) and positions (k, 2 or 3); got {t.shape}, {x.shape}"
            )
        if not MIN_SAMPLES <= len(t) <= MAX_SAMPLES:
            raise InvalidInput(
                f"{where}: give {MIN_SAMPLES} to {MAX_SAMPLES} samples; got {len(t)}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
            raise InvalidInput(f"{where}: every time and position must be a finite number")
        steps = np.diff(t)
        if not np.all(steps > 0):
            k = int(np.argmax(~(steps > 0)))
            raise InvalidInput(
                f"{where}: the times must increase; sample {k + 2} is at {t[k + 1]:g} s, "
                f"after {t[k]:g} s"
            )
        object.__setattr__(self, "times", t - t[0])
        object.__setattr__(self, "positions", x)
        check_smooth(self.times, x, where)

    @cached_property
    def slopes(self) -> np.ndarray:
        """The spline's velocities [m/s] at the samples."""
        return knot_slopes(self.times, self.positions)

    @property
    def start(self) -> np.ndarray:  # type: ignore[override]
        """The first sample [m]."""
        return self.positions[0]

    @property
    def duration(self) -> float:
        """The last sample's time [s]."""
        return float(self.times[-1])

    @property
    def length(self) -> float:
        """Length [m] of the polyline through the samples."""
        return float(np.sum(np.linalg.norm(np.diff(self.positions, axis=0), axis=1)))

    def samples(self, t) -> np.ndarray:
        """The spline's position [m], velocity [m/s] and acceleration [m/s^2] at ``t`` [s]."""
        times = np.atleast_1d(np.asarray(t, dtype=float))
        out = spline_values(self.times, self.positions, self.slopes, times)
        out[(times < 0) | (times >= self.duration), 1:] = 0.0  # at rest before and after
        return out

    def describe(self) -> str:
        """The samples in a few words."""
        where = f" of {self.source}" if self.source else ""
        return f"the {len(self.times)} samples{where} over {self.duration:.3g} s"


def check_smooth(t: np.ndarray, x: np.ndarray, where: str) -> None:
    """Refuse samples whose spline acceleration the sampling does not resolve (module doc).

    Raises:
        InvalidInput: Naming the sample where the two splines differ most and by how much.
    """
    keep = np.unique(np.r_[np.arange(0, len(t), 2), len(t) - 1])
    full = spline_values(t, x, knot_slopes(t, x), t)[:, 2]
    half = spline_values(t[keep], x[keep], knot_slopes(t[keep], x[keep]), t)[:, 2]
    gap = np.linalg.norm(full - half, axis=1)
    peak = float(np.max(np.linalg.norm(full, axis=1)))
    allowed = SMOOTH_TOLERANCE * peak + SMOOTH_FLOOR
    k = int(np.argmax(gap))
    if gap[k] > allowed:
        raise InvalidInput(
            f"{where} are not smooth enough to differentiate: at sample {k + 1} "
            f"(t = {t[k]:.4g} s) the acceleration of the spline through every sample and through "
            f"every other one differ by {gap[k]:.3g} m/s^2, more than {allowed:.3g} m/s^2 "
            f"({SMOOTH_TOLERANCE:.0%} of the peak {peak:.3g} m/s^2); give samples at rest at "
            "both ends, without noise or corners, or more densely"
        )


def read_samples_csv(file: str | FilePath) -> SampledPath:
    """The path of a CSV file of rows ``t, x, y[, z]`` ([s], [m]); a first row of names is
    skipped, as are blank lines and lines starting with ``#``.

    Raises:
        InvalidInput: On a missing or unreadable file, a row that is not 3 or 4 numbers, rows
            of different lengths, or samples the path refuses (:class:`SampledPath`).
    """
    file = FilePath(file)
    try:
        with file.open(newline="", encoding="utf-8") as handle:
            rows = [
                row for row in csv.reader(handle) if row and not row[0].lstrip().startswith("#")
            ]
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidInput(f"cannot read the samples file {file}: {err}") from None
    values = []
    for number, row in enumerate(rows, start=1):
        try:
            values.append([float(cell) for cell in row])
        except ValueError:
            if number == 1 and values == []:
                continue  # the header
            raise InvalidInput(
                f"{file}: row {number} is not numbers: {','.join(row)[:80]!r}; each row is "
                "t, x, y[, z] in s and m"
            ) from None
        if len(values[-1]) not in (3, 4) or len(values[-1]) != len(values[0]):
            raise InvalidInput(
                f"{file}: row {number} has {len(values[-1])} values; each row is t, x, y[, z] "
                "(the same count in every row)"
            )
    if not values:
        raise InvalidInput(f"{file}: holds no samples; each row is t, x, y[, z] in s and m")
    data = np.array(values)
    return SampledPath(data[:, 0], data[:, 1:], source=str(file))
