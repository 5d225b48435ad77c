"""Straight reinforcing bars: their geometry, layers of parallel bars, and their division into segments.

A `Bar` runs from `start` to `end` [m] with diameter `diameter` [m]. `layer_bars` lays out the parallel bars of a
reinforcement layer (a mesh of bars in one plane is two layers, one per direction) in a body's bounding box.
`divide` cuts each bar into equal segments no longer than a target length and returns the bar nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from femdem.errors import InputError

AXES = {"x": 0, "y": 1, "z": 2}
#: more segments than this is a mistake (a segment length in the wrong unit), not a model
MAX_SEGMENTS = 2_000_000


@dataclass(frozen=True)
class Bar:
    """A straight bar from `start` to `end` [m], diameter `diameter` [m]."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    diameter: float
    name: str = "bar"

    def __post_init__(self):
        if not (self.diameter > 0.0 and math.isfinite(self.diameter)):
            raise InputError(f"{self.name}: diameter = {self.diameter:g}: must be > 0")
        if self.length <= 0.0:
            raise InputError(f"{self.name}: start and end are the same point")

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    @property
    def area(self) -> float:
        return 0.25 * math.pi * self.diameter**2


def layer_bars(lo, hi, *, direction: str, normal: str, value: float, spacing: float, diameter: float,
               cover: float, name: str = "layer") -> list[Bar]:
    """The bars of one layer: parallel to `direction`, in the plane `normal` = `value`, `spacing` apart [m].

    The bars run along `direction` across the box [lo, hi] less `cover` at each end; across the third axis they are
    centred in the box, the outer ones at least `cover` from its faces (cover measured to the bar's axis).
    """
    d, n = AXES[direction], AXES[normal]
    if d == n:
        raise InputError(f"{name}: direction and normal are both {direction}")
    if spacing < diameter:
        raise InputError(f"{name}: spacing = {spacing:g} m is less than the diameter {diameter:g} m (the bars would "
                         "overlap)")
    c = 3 - d - n
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if not lo[n] < value < hi[n]:
        raise InputError(f"{name}: value = {value:g} m lies outside the body ({lo[n]:g} .. {hi[n]:g} m along {normal})")
    width = hi[c] - lo[c] - 2.0 * cover
    if hi[d] - lo[d] - 2.0 * cover <= 0.0 or width < 0.0:
        raise InputError(f"{name}: cover = {cover:g} m leaves no room for a bar in the body "
                         f"({hi[d] - lo[d]:g} x {hi[c] - lo[c]:g} m)")
    count = int(math.floor(width / spacing + 1e-9)) + 1
    first = lo[c] + 0.5 * (hi[c] - lo[c]) - 0.5 * (count - 1) * spacing
    bars = []
    for k in range(count):
        p, q = np.zeros(3), np.zeros(3)
        p[n] = q[n] = value
        p[c] = q[c] = first + k * spacing
        p[d], q[d] = lo[d] + cover, hi[d] - cover
        bars.append(Bar(tuple(p), tuple(q), diameter, f"{name} bar {k}"))
    return bars


def divide(bars: list[Bar], segment: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nodes and segments of the bars, each bar cut into equal segments of at most `segment` [m] (None: its
    diameter).

    Returns node_x (n, 3) [m], seg_nodes (s, 2) int64, seg_bar (s,) int64 (the bar of each segment) and node_bar
    (n,) int64. The nodes of a bar are consecutive; bars share no nodes.
    """
    xs, segs, seg_bar, node_bar = [], [], [], []
    first = 0
    total = sum(b.length / (b.diameter if segment is None else segment) for b in bars)
    if total > MAX_SEGMENTS:
        raise InputError(f"reinforcement.segment = {segment:g} m cuts the bars into {total:.3g} segments (more than "
                         f"{MAX_SEGMENTS:.0e}): give a longer segment (default: each bar's diameter)")
    for k, bar in enumerate(bars):
        target = bar.diameter if segment is None else segment
        count = max(1, int(math.ceil(bar.length / target - 1e-9)))
        t = np.linspace(0.0, 1.0, count + 1)[:, None]
        xs.append((1.0 - t) * np.asarray(bar.start) + t * np.asarray(bar.end))
        segs.append(first + np.column_stack([np.arange(count), np.arange(1, count + 1)]))
        seg_bar.append(np.full(count, k))
        node_bar.append(np.full(count + 1, k))
        first += count + 1
    if not bars:
        return np.zeros((0, 3)), np.zeros((0, 2), np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    return (np.ascontiguousarray(np.vstack(xs)), np.vstack(segs).astype(np.int64),
            np.concatenate(seg_bar).astype(np.int64), np.concatenate(node_bar).astype(np.int64))


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points p (n, 3) to the segment a-b, and the segment parameter s in [0, 1] of the nearest
    point."""
    ab = b - a
    s = np.clip((p - a) @ ab / float(ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * ab), axis=1), s


def spheres_in_bars(bars: list[Bar], x: np.ndarray) -> np.ndarray:
    """Mask of the spheres whose centre lies inside a bar (closer to its axis than its radius): they give their
    place to the steel."""
    inside = np.zeros(len(x), bool)
    for bar in bars:
        a, b = np.asarray(bar.start, float), np.asarray(bar.end, float)
        near = _near(x, a, b, 0.5 * bar.diameter)
        dist, _ = point_segment_distance(x[near], a, b)
        inside[near[dist < 0.5 * bar.diameter]] = True
    return inside


def _near(x: np.ndarray, a: np.ndarray, b: np.ndarray, reach: float) -> np.ndarray:
    """Indices of the points within the bounding box of segment a-b padded by `reach`."""
    lo, hi = np.minimum(a, b) - reach, np.maximum(a, b) + reach
    return np.flatnonzero(np.all((x >= lo) & (x <= hi), axis=1))
