"""Dense random polydisperse sphere packings inside a region.

Algorithm (collective rearrangement by energy minimisation, after Jodrey & Tory 1985 and
Mościński & Bargieł 1989, with the FIRE minimiser of Bitzek et al. 2006, doi:10.1103/PhysRevLett.97.170201):

1. choose the count ``n = phi * V_eff / <4/3 pi r^3>`` from the target solid fraction ``phi`` and the
   region volume eroded by 0.42 mean radii (the wall layer is looser than the bulk; see `expected_count`);
2. draw radii uniform in ``[R (1 - S), R (1 + S)]`` and centres uniform where each sphere fits in the region
   (``numpy.random.default_rng(seed)``, radii first, then centres);
3. shrink every radius by a common factor ``s0`` (solid fraction `start_fraction`), then grow ``s`` linearly
   to 1 over `growth_steps` steps while FIRE minimises the overlap energy
   ``E = 1/2 sum_pairs delta_ab^2 + 1/2 sum_walls delta_aw^2`` (``delta`` = overlap depth, unit mass and
   stiffness) — the growth is isotropic, so the structure is;
4. keep minimising at ``s = 1`` until the largest overlap is below `overlap_tolerance` times the smaller
   radius (or `max_steps`); if the largest overlap stalls (the region is jammed: too small or oddly shaped
   for the estimated count), drop the 0.5 % most overlapped spheres and go on (``info["removed"]``);
5. project any sphere that still pokes through a wall back inside (exact containment).

Neighbours come from a Verlet list (`femdem.dem.neighbours.find_pairs` with a skin), rebuilt when the
largest displacement plus the radius growth since the last build could close the skin. Every kernel
gathers per particle and every reduction is serial, so the result is bitwise identical across runs and
thread counts for a given seed.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from femdem.dem.neighbours import find_pairs
from femdem.dem.regions import Region
from femdem.errors import InputError

MAX_SPHERES = 2_000_000
"""Default upper bound on the sphere count of one packing (memory and time guard)."""

CONTACT_TOLERANCE = 0.01
"""Two spheres are in (near) contact when ``d <= (1 + CONTACT_TOLERANCE)(r_a + r_b)``."""

INTERIOR_DEPTH_FACTOR = 2.0
"""Interior statistics use the region eroded by this many maximum radii."""

_QUADRATURE_POINTS = 512
_SKIN = 0.5     # Verlet-list skin [mean radii]; any value gives the same packing, only the cost changes
_DT_MAX = 0.4   # FIRE largest step (unit mass and stiffness: the stable limit is ~0.5 here)
_JAM_CHECK = 400  # steps between jamming checks after growth; a stalled check drops the 0.5 % most overlapped
_QUADRATURE_SEED = 20261214


# --------------------------------------------------------------------------------------------- kernels

@njit(cache=True)
def _symmetric_csr(n, pairs, start, nbr):
    """Both directions of the half list `pairs` (a < b) as CSR rows: nbr[start[i]:start[i+1]]."""
    for i in range(n + 1):
        start[i] = 0
    m = pairs.shape[0]
    for k in range(m):
        start[pairs[k, 0] + 1] += 1
        start[pairs[k, 1] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:n].copy()
    for k in range(m):
        a = pairs[k, 0]
        b = pairs[k, 1]
        nbr[fill[a]] = b
        fill[a] += 1
        nbr[fill[b]] = a
        fill[b] += 1


@njit(parallel=True, cache=True)
def _overlap_forces(x, r, start, nbr, force, overlap_rel):
    """Repulsion ``delta_ab n_ab`` from every overlapping neighbour, gathered per particle.

    overlap_rel[i] = max over neighbours of delta_ab / min(r_a, r_b).
    """
    n = x.shape[0]
    for i in prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        worst = 0.0
        for s in range(start[i], start[i + 1]):
            j = nbr[s]
            d0 = x[i, 0] - x[j, 0]
            d1 = x[i, 1] - x[j, 1]
            d2 = x[i, 2] - x[j, 2]
            dd = d0 * d0 + d1 * d1 + d2 * d2
            contact = r[i] + r[j]
            if dd < contact * contact:  # most list entries are apart: no square root for them
                d = math.sqrt(dd)
                delta = contact - d
                if d > 0.0:
                    inv = delta / d
                    fx += d0 * inv
                    fy += d1 * inv
                    fz += d2 * inv
                else:  # coincident centres: separate along x, the lower id to -x
                    fx += delta if i > j else -delta
                rel = delta / min(r[i], r[j])
                if rel > worst:
                    worst = rel
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        overlap_rel[i] = worst


@njit(cache=True)
def _power_norms(force, v):
    """Serial (thread-count independent) sums: P = F.v, |F|^2, |v|^2."""
    p = 0.0
    f2 = 0.0
    v2 = 0.0
    for i in range(force.shape[0]):
        for k in range(3):
            p += force[i, k] * v[i, k]
            f2 += force[i, k] * force[i, k]
            v2 += v[i, k] * v[i, k]
    return p, f2, v2


@njit(cache=True)
def _max(a):
    m = -np.inf
    for i in range(a.shape[0]):
        if a[i] > m:
            m = a[i]
    return m


@njit(parallel=True, cache=True)
def _fire_move(x, v, force, dt, alpha, mix, x_ref, disp2):
    """FIRE velocity mixing ``v <- (1 - alpha) v + mix F`` then ``v += dt F``, ``x += dt v``.

    disp2[i] = |x_i - x_ref_i|^2 after the move (for the Verlet-list check).
    """
    n = x.shape[0]
    for i in prange(n):
        d2 = 0.0
        for k in range(3):
            vk = (1.0 - alpha) * v[i, k] + mix * force[i, k] + dt * force[i, k]
            v[i, k] = vk
            x[i, k] += dt * vk
            dk = x[i, k] - x_ref[i, k]
            d2 += dk * dk
        disp2[i] = d2


# ------------------------------------------------------------------------------------------------- API

@dataclass(frozen=True)
class PackingStats:
    """Figures of a packing (see `packing_stats`). Fractions are dimensionless."""

    n_particles: int
    solid_fraction: float            # whole region
    interior_solid_fraction: float   # region eroded by `interior_depth`
    n_interior_particles: int        # centres in the interior
    fabric_anisotropy: float         # |F - I/3| (Frobenius), F = <n n> over interior near-contacts
    n_interior_contacts: int
    mean_coordination: float         # near-contacts per interior sphere
    max_overlap: float               # max (r_a + r_b - d) / min(r_a, r_b) over all pairs, >= 0
    max_wall_excess: float           # max (signed_distance(x) + r) [m]: <= 0 when all spheres are inside
    interior_depth: float            # [m]
    contact_tolerance: float

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class Packing:
    """A packing: ``particle_x`` (n, 3) centres [m], ``particle_radius`` (n,) [m], its `stats` and the
    parameters that made it (`info`, for the file header)."""

    particle_x: np.ndarray
    particle_radius: np.ndarray
    stats: PackingStats
    info: dict = field(default_factory=dict)

    @property
    def n_particles(self) -> int:
        return int(self.particle_radius.shape[0])

    def header(self) -> str:
        """Comment lines for `femdem.dem.packing_file.write_packing`."""
        from femdem import __version__

        lines = [f"femdem {__version__} dense random packing (FIRE collective rearrangement, femdem.dem.packing)"]
        lines.append(" ".join(f"{k}={v}" for k, v in self.info.items()))
        s = self.stats
        lines.append(f"spheres={s.n_particles} interior_solid_fraction={s.interior_solid_fraction:.5f} "
                     f"fabric_anisotropy={s.fabric_anisotropy:.5f} mean_coordination={s.mean_coordination:.4f} "
                     f"max_overlap={s.max_overlap:.3e}")
        lines.append("columns: x y z r [m]")
        return "\n".join(lines)


def radius_parameters(particle_radius: np.ndarray) -> tuple[float, float]:
    """(mean radius, relative spread to two digits) of a packing's radii: the `pack_region` arguments that pack
    another body alike (the spread S of radii in [R (1 - S), R (1 + S)] read off their extremes)."""
    r = np.asarray(particle_radius, float)
    return float(r.mean()), round(float((r.max() - r.min()) / (r.max() + r.min())), 2)


def expected_count(region: Region, radius: float, spread: float, target_fraction: float = 0.625,
                   wall_depth_factor: float = 0.42) -> int:
    """Sphere count for `target_fraction` in the region eroded by `wall_depth_factor` mean radii.

    ``<r^3> = R^3 (1 + S^2)`` for radii uniform in ``[R(1-S), R(1+S)]``.
    """
    mean_volume = 4.0 / 3.0 * math.pi * radius ** 3 * (1.0 + spread ** 2)
    return int(round(target_fraction * region.inner_volume(wall_depth_factor * radius) / mean_volume))


def validate_parameters(region: Region, radius: float, spread: float, *, target_fraction: float = 0.625,
                        max_spheres: int = MAX_SPHERES, names: dict | None = None) -> int:
    """Check the inputs of `pack_region`; return the sphere count. Raise `InputError` (one line)."""
    nm = {"radius": "radius", "spread": "spread", "region": "region", "target_fraction": "target_fraction",
          "max_spheres": "max_spheres"}
    nm.update(names or {})
    radius = float(radius)
    spread = float(spread)
    if not (math.isfinite(radius) and radius > 0.0):
        raise InputError(f"{nm['radius']} = {radius:g}: must be > 0")
    if not (math.isfinite(spread) and 0.0 <= spread < 1.0):
        raise InputError(f"{nm['spread']} = {spread:g}: must be in [0, 1)")
    if not (0.3 <= target_fraction <= 0.64):
        raise InputError(f"{nm['target_fraction']} = {target_fraction:g}: must be in [0.3, 0.64]")
    r_max = radius * (1.0 + spread)
    if region.min_width < 4.0 * r_max:
        raise InputError(f"{nm['region']} smallest width {region.min_width:g} m: must be >= 4 R (1 + S) = "
                         f"{4.0 * r_max:g} m")
    n = expected_count(region, radius, spread, target_fraction)
    if n > max_spheres:
        raise InputError(f"{nm['region']} with {nm['radius']} = {radius:g} holds about {n} spheres: must be <= "
                         f"{max_spheres} ({nm['max_spheres']})")
    return n


def pack_region(region: Region, radius: float, spread: float, seed: int = 0, *,
                target_fraction: float = 0.625, overlap_tolerance: float = 0.002, start_fraction: float = 0.4,
                growth_steps: int = 200, max_steps: int = 20000, max_spheres: int = MAX_SPHERES,
                progress: bool = False, names: dict | None = None) -> Packing:
    """Dense random packing of polydisperse spheres entirely inside `region`.

    Parameters
    ----------
    region : Region (`Box`, `Cylinder`, `Sphere`, or a `Region` subclass with ``signed_distance`` and ``bounds``)
    radius : mean radius R [m], > 0
    spread : relative spread S, radii uniform in ``[R (1 - S), R (1 + S)]``, 0 <= S < 1
    seed : seed of ``numpy.random.default_rng``; the packing is a deterministic function of all arguments
    target_fraction : solid fraction aimed at away from the walls (the count follows from it)
    overlap_tolerance : the final minimisation stops when every overlap is below this times the smaller radius
    start_fraction : solid fraction at which growth starts
    growth_steps : FIRE steps over which radii grow to their final size
    max_steps : cap on all FIRE steps (the packing is returned with its stats even if the cap is reached;
        then ``stats.max_overlap`` exceeds `overlap_tolerance`)
    progress : show a progress bar (`femdem.progress`)

    Returns
    -------
    Packing with `packing_stats` of the result.
    """
    n = validate_parameters(region, radius, spread, target_fraction=target_fraction, max_spheres=max_spheres,
                            names=names)
    if not (0.0 < overlap_tolerance <= 0.05):
        raise InputError(f"overlap_tolerance = {overlap_tolerance:g}: must be in (0, 0.05]")
    if not (0.0 < start_fraction <= target_fraction) or growth_steps < 0 or max_steps < 1:
        raise InputError(f"start_fraction = {start_fraction:g}, growth_steps = {growth_steps}, max_steps = "
                         f"{max_steps}: need 0 < start_fraction <= target_fraction, growth_steps >= 0, max_steps >= 1")
    rng = np.random.default_rng(seed)
    r_final = rng.uniform(radius * (1.0 - spread), radius * (1.0 + spread), n) if spread > 0 else np.full(n, radius)
    x = _random_centres(region, r_final, rng)
    # spatial order (cells of about 2 mean radii, in z-fastest layout) keeps neighbours close in memory
    order = _spatial_order(x, 2.0 * radius)
    x = np.ascontiguousarray(x[order])
    r_final = np.ascontiguousarray(r_final[order])

    phi0 = 4.0 / 3.0 * math.pi * float(np.sum(r_final ** 3)) / region.volume
    s0 = min(1.0, (start_fraction / phi0) ** (1.0 / 3.0))
    x, keep, steps = _relax(region, x, r_final, s0, growth_steps, max_steps, overlap_tolerance, progress)
    n_removed = n - keep.size
    r_final = np.ascontiguousarray(r_final[keep])
    x = _project_inside(region, x, r_final)

    stats = packing_stats(x, r_final, region)
    info = {"region": _describe(region), "radius": repr(float(radius)), "spread": repr(float(spread)),
            "seed": int(seed), "target_fraction": target_fraction, "overlap_tolerance": overlap_tolerance,
            "start_fraction": start_fraction, "growth_steps": growth_steps, "max_steps": max_steps,
            "steps": steps, "removed": n_removed}
    return Packing(x, r_final, stats, info)


def _describe(region: Region) -> str:
    fields = getattr(region, "__dataclass_fields__", None)
    if not fields:
        return type(region).__name__
    return type(region).__name__ + "(" + ",".join(f"{k}={getattr(region, k)!r}".replace(" ", "")
                                                  for k in fields) + ")"


def _spatial_order(x: np.ndarray, cell: float) -> np.ndarray:
    """Stable permutation sorting points by a coarse cell index (x slowest, z fastest)."""
    lo = x.min(axis=0)
    ijk = np.floor((x - lo) / cell).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    return np.argsort(key, kind="stable")


def _random_centres(region: Region, r: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Centres uniform in the part of the region where each sphere fits (rejection in the bounding box)."""
    lo, hi = region.bounds
    n = r.shape[0]
    x = np.empty((n, 3))
    todo = np.arange(n)
    for _ in range(1000):
        if todo.size == 0:
            return x
        # draw in the bounding box shrunk by each radius (exact for a box: no rejection)
        lo_i = lo + r[todo, None]
        hi_i = hi - r[todo, None]
        p = lo_i + (hi_i - lo_i) * rng.random((todo.size, 3))
        ok = region.signed_distance(p) <= -r[todo]
        x[todo[ok]] = p[ok]
        todo = todo[~ok]
    raise InputError(f"{_describe(region)}: cannot place spheres inside the region (is it too thin?)")


def _relax(region, x, r_final, s0, growth_steps, max_steps, tol, progress):
    """FIRE minimisation of the overlap energy while radii grow from s0 r to r (see module docstring).

    Returns the centres, the indices of the spheres kept (see `_JAM_CHECK`) and the number of steps.
    """
    from femdem.progress import progress_bar

    x = np.ascontiguousarray(x, dtype=np.float64)
    keep = np.arange(x.shape[0])
    r_mean = float(np.mean(r_final))
    r_max = float(np.max(r_final))
    skin = _SKIN * r_mean
    # FIRE constants (Bitzek et al. 2006); unit mass and stiffness, so times are dimensionless
    dt_max, dt0, alpha0, f_inc, f_dec, f_alpha, n_min = _DT_MAX, 0.05, 0.1, 1.1, 0.5, 0.99, 5
    dt, alpha, since_negative = dt0, alpha0, 0
    v = np.zeros_like(x)
    s_build = -1.0
    worst_at_check = np.inf
    step = 0
    with (progress_bar(max_steps, "packing", unit="steps") if progress else contextlib.nullcontext(_NoBar())) as bar:
        while step < max_steps:
            growing = step < growth_steps
            s = s0 + (1.0 - s0) * min(1.0, (step + 1) / growth_steps) if growing else 1.0
            if s_build < 0.0:  # (re)allocate after start or removal
                n = x.shape[0]
                rk = r_final[keep]
                force = np.zeros_like(x)
                overlap_rel = np.zeros(n)
                disp2 = np.zeros(n)
                start = np.empty(n + 1, np.int64)
                x_ref = x.copy()
            r = s * rk
            if s_build < 0.0 or 2.0 * math.sqrt(_max(disp2)) + 2.0 * (s - s_build) * r_max >= skin:
                pairs, _ = find_pairs(x, r + 0.5 * skin, 1.0)
                nbr = np.empty(2 * pairs.shape[0], np.int64)
                _symmetric_csr(n, pairs, start, nbr)
                wall_ids = np.flatnonzero(region.signed_distance(x) + r + 0.5 * skin > 0.0)
                x_ref[:] = x
                disp2[:] = 0.0
                s_build = s
            _overlap_forces(x, r, start, nbr, force, overlap_rel)
            if wall_ids.size:
                xw = x[wall_ids]
                # walls stand tol r inside the region, so a converged packing needs no projection
                excess = region.signed_distance(xw) + (1.0 + tol) * r[wall_ids]
                hit = excess > 0.0
                if hit.any():
                    ids = wall_ids[hit]
                    force[ids] -= excess[hit, None] * region.normal(xw[hit])
                    overlap_rel[ids] = np.maximum(overlap_rel[ids], excess[hit] / r[ids])
            worst = _max(overlap_rel)
            if not growing and worst <= tol:
                break
            if not growing and (step - growth_steps) % _JAM_CHECK == _JAM_CHECK - 1:
                if worst > 0.7 * worst_at_check:  # stalled: the region holds too many spheres (jammed)
                    k = max(1, x.shape[0] // 200)
                    drop = np.argsort(-overlap_rel, kind="stable")[:k]
                    mask = np.ones(x.shape[0], bool)
                    mask[drop] = False
                    x, v, keep = np.ascontiguousarray(x[mask]), np.ascontiguousarray(v[mask]), keep[mask]
                    s_build, worst_at_check = -1.0, np.inf
                    dt, alpha, since_negative = dt0, alpha0, 0
                    v[:] = 0.0
                    continue
                worst_at_check = worst
            p, f2, v2 = _power_norms(force, v)
            if p > 0.0:
                since_negative += 1
                if since_negative > n_min:
                    dt = min(dt * f_inc, dt_max)
                    alpha *= f_alpha
            else:
                since_negative = 0
                dt *= f_dec
                alpha = alpha0
                x -= 0.5 * dt * v  # FIRE 2.0 (Guénolé et al. 2020): step back half a step on uphill motion
                v[:] = 0.0
            mix = alpha * math.sqrt(v2 / f2) if f2 > 0.0 else 0.0
            _fire_move(x, v, force, dt, alpha, mix, x_ref, disp2)
            step += 1
            if step % 100 == 0:
                bar.advance(100, sim=f"s={s:.4f} overlap={worst:.2e} spheres={x.shape[0]}")
    return x, keep, step


class _NoBar:
    def advance(self, steps=1, **fields):
        pass


def _project_inside(region: Region, x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Move spheres that poke out of the region back inside along the normal (a few passes at corners)."""
    x = x.copy()
    for _ in range(8):
        excess = region.signed_distance(x) + r
        out = np.flatnonzero(excess > 0.0)
        if out.size == 0:
            break
        # 1e-9 r further in, so that signed_distance(x) + r <= 0 holds despite rounding
        x[out] -= (excess[out] + 1e-9 * r[out])[:, None] * region.normal(x[out])
    return x


def _quadrature_points() -> np.ndarray:
    """512 fixed points uniform in the unit ball, in antithetic pairs (p, -p): zero first moment."""
    rng = np.random.default_rng(_QUADRATURE_SEED)
    half = _QUADRATURE_POINTS // 2
    d = rng.normal(size=(half, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    p = d * rng.random(half)[:, None] ** (1.0 / 3.0)
    return np.concatenate([p, -p])


def packing_stats(particle_x: np.ndarray, particle_radius: np.ndarray, region: Region, *,
                  contact_tolerance: float = CONTACT_TOLERANCE,
                  interior_depth: float | None = None) -> PackingStats:
    """Solid fraction, fabric anisotropy, coordination and overlaps of a packing in `region`.

    - interior = points at least `interior_depth` inside the region (default 2 max radii);
    - interior solid fraction = (volume of spheres inside the interior) / (interior volume). Spheres wholly
      inside count their full volume; each sphere that crosses the interior boundary counts the fraction of
      512 fixed quadrature points (uniform in the ball, antithetic pairs) that fall in the interior;
    - near-contact: ``d <= (1 + contact_tolerance)(r_a + r_b)``; interior contacts have their contact point
      (on the centre line, in the middle of the overlap or gap) in the interior;
    - fabric anisotropy = ``|F - I/3|`` (Frobenius) with ``F = <n n>`` over interior contacts (0 when isotropic;
      for M independent random normals its expected square is 2 / (3 M));
    - mean coordination = near-contacts (with any sphere) per sphere whose centre is in the interior.
    """
    x = np.ascontiguousarray(particle_x, dtype=np.float64)
    r = np.ascontiguousarray(particle_radius, dtype=np.float64)
    n = r.shape[0]
    depth = INTERIOR_DEPTH_FACTOR * float(r.max()) if interior_depth is None else float(interior_depth)
    sd = region.signed_distance(x)
    volume = 4.0 / 3.0 * math.pi * r ** 3

    # interior solid volume: full spheres + quadrature over the boundary-crossing ones
    rel = sd + depth  # < -r: wholly interior; >= r: wholly outside the interior
    solid = float(np.sum(volume[rel <= -r]))
    cross = np.flatnonzero((rel > -r) & (rel < r))
    q = _quadrature_points()
    for chunk in np.array_split(cross, max(1, cross.size // 2000)):
        if chunk.size == 0:
            continue
        pts = (x[chunk, None, :] + r[chunk, None, None] * q[None, :, :]).reshape(-1, 3)
        inside = (region.signed_distance(pts) <= -depth).reshape(chunk.size, -1)
        solid += float(np.sum(volume[chunk] * inside.mean(axis=1)))
    interior_volume = region.inner_volume(depth)
    interior_fraction = solid / interior_volume if interior_volume > 0 else float("nan")

    pairs, dist = find_pairs(x, r, 1.0 + contact_tolerance)
    a, b = pairs[:, 0], pairs[:, 1]
    overlap = r[a] + r[b] - dist
    max_overlap = float(max(0.0, np.max(overlap / np.minimum(r[a], r[b])))) if len(pairs) else 0.0
    nvec = (x[b] - x[a]) / np.maximum(dist, 1e-300)[:, None]
    contact_point = x[a] + nvec * (r[a] - 0.5 * overlap)[:, None]
    interior_contact = region.signed_distance(contact_point) <= -depth if len(pairs) else np.zeros(0, bool)
    ni = nvec[interior_contact]
    if ni.shape[0]:
        fabric = ni.T @ ni / ni.shape[0]
        anisotropy = float(np.linalg.norm(fabric - np.eye(3) / 3.0))
    else:
        anisotropy = float("nan")
    interior_particle = sd <= -depth
    degree = np.bincount(a, minlength=n) + np.bincount(b, minlength=n)
    n_int = int(interior_particle.sum())
    coordination = float(degree[interior_particle].mean()) if n_int else float("nan")
    return PackingStats(
        n_particles=int(n),
        solid_fraction=float(np.sum(volume) / region.volume),
        interior_solid_fraction=float(interior_fraction),
        n_interior_particles=n_int,
        fabric_anisotropy=anisotropy,
        n_interior_contacts=int(ni.shape[0]),
        mean_coordination=coordination,
        max_overlap=max_overlap,
        max_wall_excess=float(np.max(sd + r)),
        interior_depth=depth,
        contact_tolerance=float(contact_tolerance),
    )
