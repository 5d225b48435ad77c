"""Regions a packing fills: predicates on points with a signed distance.

Every region answers, for points ``p`` of shape (n, 3) in metres:

- ``signed_distance(p)`` (n,) [m]: negative inside, zero on the boundary, positive outside (exact
  Euclidean distance for `Box`, `Cylinder` and `Sphere`);
- ``normal(p)`` (n, 3): outward unit gradient of the signed distance (the direction that takes a point
  out of the region fastest);
- ``contains(p)`` (n,) bool: ``signed_distance(p) <= 0``;
- ``bounds``: ``(lo, hi)`` corners of an axis-aligned bounding box;
- ``volume`` [m^3] and ``inner_volume(depth)`` [m^3], the volume of the points at least ``depth`` inside;
- ``min_width`` [m]: the smallest thickness across the region (a packing needs several spheres across).

`Region` is the interface: a later region (a mesh element set, a CSG combination) only has to implement
`signed_distance` and `bounds`; `normal`, `volume` and `inner_volume` then fall back to central finite
differences and a fixed-seed Monte Carlo estimate. A sphere of radius r centred at c lies entirely inside
a region when ``signed_distance(c) <= -r`` (exact for the three shapes here, which are convex).
"""

from __future__ import annotations

import abc

import math
from dataclasses import dataclass

import numpy as np

from femdem.errors import InputError

_MC_SAMPLES = 400_000
_MC_SEED = 20261214


class Region(abc.ABC):
    """Interface of a region to pack. Subclasses implement `signed_distance` and `bounds`."""

    @abc.abstractmethod
    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to the boundary [m], negative inside."""

    @property
    @abc.abstractmethod
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) corners of a box that holds the region [m]."""

    def contains(self, points: np.ndarray) -> np.ndarray:
        return self.signed_distance(points) <= 0.0

    def normal(self, points: np.ndarray) -> np.ndarray:
        """Outward unit normal by central differences of `signed_distance` (override when known)."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        lo, hi = self.bounds
        h = 1e-6 * float(np.max(hi - lo))
        g = np.empty_like(p)
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            g[:, k] = self.signed_distance(p + e) - self.signed_distance(p - e)
        return g / np.maximum(np.linalg.norm(g, axis=1), 1e-300)[:, None]

    @property
    def volume(self) -> float:
        return self.inner_volume(0.0)

    def inner_volume(self, depth: float) -> float:
        """Volume of ``{p : signed_distance(p) <= -depth}`` by Monte Carlo (fixed seed, 4e5 points)."""
        lo, hi = self.bounds
        rng = np.random.default_rng(_MC_SEED)
        p = lo + (hi - lo) * rng.random((_MC_SAMPLES, 3))
        return float(np.prod(hi - lo) * np.mean(self.signed_distance(p) <= -depth))

    @property
    def min_width(self) -> float:
        lo, hi = self.bounds
        return float(np.min(hi - lo))


def _vec3(name: str, value, owner: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(c) for c in value)
    except (TypeError, ValueError):
        raise InputError(f"{owner}: {name} = {value!r}: must be 3 numbers") from None
    if len(v) != 3 or not all(math.isfinite(c) for c in v):
        raise InputError(f"{owner}: {name} = {value!r}: must be 3 finite numbers")
    return v


def _positive(name: str, value, owner: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise InputError(f"{owner}: {name} = {value:g}: must be > 0")
    return v


@dataclass(frozen=True)
class Box(Region):
    """Axis-aligned box ``lo <= p <= hi`` [m]; `Box.from_size((lx, ly, lz))` puts ``lo`` at the origin."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def __post_init__(self):
        lo = _vec3("lo", self.lo, "Box")
        hi = _vec3("hi", self.hi, "Box")
        if not all(h > l for l, h in zip(lo, hi)):
            size = " ".join(f"{h - l:g}" for l, h in zip(lo, hi))
            raise InputError(f"Box: size = {size}: every side must be > 0")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @classmethod
    def from_size(cls, size, origin=(0.0, 0.0, 0.0)) -> "Box":
        size = _vec3("size", size, "Box")
        origin = _vec3("origin", origin, "Box")
        return cls(origin, tuple(o + s for o, s in zip(origin, size)))

    @property
    def size(self) -> np.ndarray:
        return np.subtract(self.hi, self.lo)

    @property
    def bounds(self):
        return np.array(self.lo), np.array(self.hi)

    def signed_distance(self, points):
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        c = 0.5 * (np.array(self.lo) + np.array(self.hi))
        q = np.abs(p - c) - 0.5 * self.size
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(q.max(axis=1), 0.0)

    def normal(self, points):
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        c = 0.5 * (np.array(self.lo) + np.array(self.hi))
        sign = np.where(p >= c, 1.0, -1.0)
        q = np.abs(p - c) - 0.5 * self.size
        qpos = np.maximum(q, 0.0)
        out = np.linalg.norm(qpos, axis=1)
        g = np.zeros_like(p)
        inside = out == 0.0
        k = np.argmax(q, axis=1)  # nearest face for points inside
        g[np.flatnonzero(inside), k[inside]] = 1.0
        g[~inside] = qpos[~inside] / out[~inside, None]
        return g * sign

    @property
    def volume(self):
        return float(np.prod(self.size))

    def inner_volume(self, depth):
        return float(np.prod(np.maximum(self.size - 2.0 * depth, 0.0)))

    @property
    def min_width(self):
        return float(np.min(self.size))


@dataclass(frozen=True)
class Cylinder(Region):
    """Finite circular cylinder [m]: `centre` is the middle of the axis, `axis` its direction (any length,
    normalised here; or ``"x"``, ``"y"``, ``"z"``), `radius` and `length` (flat end faces)."""

    centre: tuple[float, float, float]
    axis: tuple[float, float, float]
    radius: float
    length: float

    def __post_init__(self):
        axis = self.axis
        if isinstance(axis, str):
            if axis not in ("x", "y", "z"):
                raise InputError(f"Cylinder: axis = {axis!r}: must be x, y, z or a vector")
            axis = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[axis]
        a = np.array(_vec3("axis", axis, "Cylinder"))
        norm = float(np.linalg.norm(a))
        if norm == 0.0:
            raise InputError("Cylinder: axis = (0, 0, 0): must be a non-zero vector")
        object.__setattr__(self, "axis", tuple(float(c) for c in a / norm))
        object.__setattr__(self, "centre", _vec3("centre", self.centre, "Cylinder"))
        object.__setattr__(self, "radius", _positive("radius", self.radius, "Cylinder"))
        object.__setattr__(self, "length", _positive("length", self.length, "Cylinder"))

    def _parts(self, points):
        p = np.atleast_2d(np.asarray(points, dtype=np.float64)) - np.array(self.centre)
        a = np.array(self.axis)
        t = p @ a
        radial = p - t[:, None] * a
        rho = np.linalg.norm(radial, axis=1)
        return t, radial, rho

    def signed_distance(self, points):
        t, _, rho = self._parts(points)
        dr = rho - self.radius
        da = np.abs(t) - 0.5 * self.length
        return np.minimum(np.maximum(dr, da), 0.0) + np.hypot(np.maximum(dr, 0.0), np.maximum(da, 0.0))

    def normal(self, points):
        t, radial, rho = self._parts(points)
        a = np.array(self.axis)
        dr = rho - self.radius
        da = np.abs(t) - 0.5 * self.length
        # radial unit vector; on the axis any perpendicular direction will do
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        perp /= np.linalg.norm(perp)
        er = np.where(rho[:, None] > 0.0, radial / np.maximum(rho, 1e-300)[:, None], perp)
        ea = np.sign(t)[:, None] * a + (t == 0.0)[:, None] * a
        wr = np.maximum(dr, 0.0)
        wa = np.maximum(da, 0.0)
        out = np.hypot(wr, wa)
        g = np.where((out > 0.0)[:, None], (wr[:, None] * er + wa[:, None] * ea) / np.maximum(out, 1e-300)[:, None],
                     np.where((dr >= da)[:, None], er, ea))
        return g

    @property
    def bounds(self):
        a = np.array(self.axis)
        c = np.array(self.centre)
        # exact box of a disc of radius R normal to a: extent R sqrt(1 - a_k^2) along axis k
        ext = 0.5 * self.length * np.abs(a) + self.radius * np.sqrt(np.maximum(1.0 - a * a, 0.0))
        return c - ext, c + ext

    @property
    def volume(self):
        return math.pi * self.radius ** 2 * self.length

    def inner_volume(self, depth):
        return math.pi * max(self.radius - depth, 0.0) ** 2 * max(self.length - 2.0 * depth, 0.0)

    @property
    def min_width(self):
        return min(2.0 * self.radius, self.length)


@dataclass(frozen=True)
class Sphere(Region):
    """Ball of `radius` [m] about `centre` [m]."""

    centre: tuple[float, float, float]
    radius: float

    def __post_init__(self):
        object.__setattr__(self, "centre", _vec3("centre", self.centre, "Sphere"))
        object.__setattr__(self, "radius", _positive("radius", self.radius, "Sphere"))

    def signed_distance(self, points):
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        return np.linalg.norm(p - np.array(self.centre), axis=1) - self.radius

    def normal(self, points):
        d = np.atleast_2d(np.asarray(points, dtype=np.float64)) - np.array(self.centre)
        n = np.linalg.norm(d, axis=1)
        g = d / np.maximum(n, 1e-300)[:, None]
        g[n == 0.0] = (1.0, 0.0, 0.0)
        return g

    @property
    def bounds(self):
        c = np.array(self.centre)
        return c - self.radius, c + self.radius

    @property
    def volume(self):
        return 4.0 / 3.0 * math.pi * self.radius ** 3

    def inner_volume(self, depth):
        return 4.0 / 3.0 * math.pi * max(self.radius - depth, 0.0) ** 3

    @property
    def min_width(self):
        return 2.0 * self.radius
