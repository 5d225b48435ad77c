"""``femdem study fe-wave``: does the FE bar carry a P-wave at the closed-form speed?

A prismatic hex8 bar along x, its x = 0 end driven by a prescribed velocity v_x(t) = V (1 - cos(pi t / t_r)) / 2
for t < t_r, then V (a smooth step: a compressive front). Stations along the bar record the time at which
v_x first reaches V / 2; a least-squares line through (arrival time, station position) gives the measured speed.

Closed forms (which one applies depends on the lateral faces, option ``lateral``):

* ``roller`` (default): u_y = 0 on the y faces, u_z = 0 on the z faces. The motion is exactly one-dimensional
  (uniaxial strain) and the speed is the dilatational one, c = sqrt((lambda + 2 mu) / rho), at every
  wavelength.
* ``free``: traction-free lateral faces. At wavelengths long compared with the width the bar is in uniaxial
  stress and c = sqrt(E / rho) (Pochhammer-Chree: lower order corrections in (nu a / lambda)^2 make short
  waves slower); the rise length must then be several widths.

The stations span 20 % to 80 % of the length and the run stops before the front reflected at the far end
comes back to them. Outputs: summary.json, case.toml, history.csv (energies, front position), fe_bar.pvd,
wave_front.png (front position vs time with the closed form).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from femdem.errors import InputError

DESCRIPTION = "P-wave in an FE bar: measured speed vs the closed form (rollers: sqrt((lambda+2mu)/rho))"

#: option -> (type, full value, quick value)
OPTIONS = {
    "length": (float, 4.0, 1.0),            # bar length [m]
    "width": (float, 0.04, 0.04),           # square cross-section edge [m]
    "elem_size": (float, 0.01, 0.02),       # hex8 edge [m]
    "young": (float, 30e9, 30e9),           # E [Pa]
    "poisson": (float, 0.2, 0.2),           # nu
    "density": (float, 2400.0, 2400.0),     # rho [kg/m^3]
    "velocity": (float, 1.0, 1.0),          # V [m/s]
    "rise_elements": (float, 20.0, 20.0),   # t_r = rise_elements * elem_size / c
    "safety": (float, 0.9, 0.9),            # dt = safety * dt_crit
    "stations": (int, 25, 11),
    "frames": (int, 20, 5),                 # .vtu frames
    "lateral": (str, "roller", "roller"),   # roller | free
}


def add_arguments(parser) -> None:
    pass


def parse_options(options: dict, quick: bool) -> dict:
    """Study parameters: defaults (full or quick) overridden by ``--set key=value``; unknown keys raise."""
    out = {k: (v[2] if quick else v[1]) for k, v in OPTIONS.items()}
    for key, raw in options.items():
        if key not in OPTIONS:
            raise InputError(f"--set {key}: unknown option; known: {', '.join(OPTIONS)}")
        kind = OPTIONS[key][0]
        try:
            out[key] = kind(raw)
        except ValueError:
            raise InputError(f"--set {key}={raw}: must be {kind.__name__}") from None
    if out["lateral"] not in ("roller", "free"):
        raise InputError(f"--set lateral={out['lateral']}: must be roller or free")
    for key in ("length", "width", "elem_size", "velocity", "rise_elements"):
        if not out[key] > 0:
            raise InputError(f"--set {key}={out[key]:g}: must be > 0")
    if out["stations"] < 2:
        raise InputError(f"--set stations={out['stations']}: must be >= 2")
    if out["elem_size"] > out["length"] / 10:
        raise InputError(f"--set elem_size={out['elem_size']:g}: must be <= length / 10")
    return out


def _write_case(path: Path, opts: dict) -> None:
    lines = ["# femdem study fe-wave: fully resolved input", "[study]", 'name = "fe-wave"']
    for key, value in opts.items():
        lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value!r}")
    path.write_text("\n".join(lines) + "\n")


def run(outdir: Path, *, quick: bool, options: dict, args=None) -> dict:
    opts = parse_options(options, quick)
    return wave_study(Path(outdir), opts)


def wave_study(outdir: Path, opts: dict) -> dict:
    from femdem import fem
    from femdem.fem.explicit import FEWork, kinetic_energy, stable_time_step, critical_time_step, strain_energy
    from femdem.fem.output import FESeries, HistoryCSV
    from femdem.progress import progress_bar

    L, b, h = opts["length"], opts["width"], opts["elem_size"]
    mat = fem.LinearElastic(opts["young"], opts["poisson"], opts["density"])
    mesh = fem.box_mesh([0.0, 0.0, 0.0], [L, b, b], h)
    x = mesh.node_x
    end = fem.node_set(mesh, fem.on_plane(0, 0.0))
    fixed = []
    if opts["lateral"] == "roller":
        for axis in (1, 2):
            sides = np.concatenate([fem.node_set(mesh, fem.on_plane(axis, 0.0, 1e-9 * b)),
                                    fem.node_set(mesh, fem.on_plane(axis, b, 1e-9 * b))])
            fixed.append(fem.Fixed(sides, (axis,)))
        theory = mat.dilatational_speed
        closed_form = "c = sqrt((lambda + 2 mu) / rho)  (rollers: uniaxial strain)"
    else:
        theory = mat.bar_speed
        closed_form = "c = sqrt(E / rho)  (free lateral faces, wavelength >> width: uniaxial stress)"
    V = opts["velocity"]
    rise = opts["rise_elements"] * h / theory
    model = fem.build_model(mesh, mat, fixed=fixed,
                            velocities=[fem.PrescribedVelocity(end, 0, fem.smooth_step(V, rise))])
    dt_crit = critical_time_step(model)
    dt = stable_time_step(model, opts["safety"])

    # stations: node columns along the bar's centre line (nearest node planes), 20 % .. 80 % of L
    planes = np.unique(np.round(x[:, 0] / h).astype(np.int64))
    want = np.linspace(0.2 * L, 0.8 * L, opts["stations"])
    station_x = np.unique(np.clip(np.round(want / (L / (len(planes) - 1))), 1, len(planes) - 2))
    station_x = station_x * (L / (len(planes) - 1))
    station_nodes = [np.flatnonzero(np.abs(x[:, 0] - sx) < 1e-6 * h) for sx in station_x]
    # run until the front has passed the last station by half a rise time; the wave reflected at the free end
    # x = L must not reach that station before the incident front has
    t_end = rise / 2 + station_x[-1] / theory + rise / 2
    if rise / 2 + station_x[-1] / theory >= (2 * L - station_x[-1]) / theory:
        raise InputError(f"fe-wave: rise_elements = {opts['rise_elements']:g} is too long for the bar: the end "
                         "reflection would reach the stations first")
    n_steps = int(math.ceil(t_end / dt))
    arrival = np.full(len(station_x), np.nan)
    prev_v = np.zeros(len(station_x))
    state = fem.FEState.zeros(model)
    work = FEWork.for_model(model)
    series = FESeries(outdir, model, "fe_bar")
    frame_every = max(1, n_steps // max(1, opts["frames"]))
    record_every = max(1, n_steps // 400)
    front_t, front_x = [], []
    line = np.flatnonzero((np.abs(x[:, 1]) < 1e-9) & (np.abs(x[:, 2]) < 1e-9))
    line = line[np.argsort(x[line, 0])]
    with HistoryCSV(outdir / "history.csv", ["time", "kinetic_energy", "strain_energy", "front_x"]) as hist, \
            progress_bar(n_steps, "fe-wave") as bar:
        series.add(state)
        for k in range(1, n_steps + 1):
            v_before = state.node_v.copy() if k % record_every == 0 else None
            force = fem.total_force(model, state, work)
            if v_before is not None:
                u_n = state.node_u.copy()
                f_int = -force          # no external loads in this study: force = -f_int(u_n)
            fem.trial_displacement(model, state, force, dt, work.u_trial)
            fem.commit(state, work.u_trial, dt)
            t_half = state.time - 0.5 * dt          # node_v is v(t - dt/2)
            v_now = np.array([state.node_v[n, 0].mean() for n in station_nodes])
            hit = np.isnan(arrival) & (v_now >= 0.5 * V)
            if hit.any():
                frac = (0.5 * V - prev_v[hit]) / (v_now[hit] - prev_v[hit])
                arrival[hit] = t_half - dt + frac * dt
            prev_v = v_now
            if v_before is not None:
                t_n = state.time - dt
                vx = v_before[line, 0]
                above = np.flatnonzero(vx >= 0.5 * V)
                fx = 0.0
                if len(above) and above[-1] + 1 < len(line):
                    i = above[-1]
                    fx = x[line[i], 0] + (vx[i] - 0.5 * V) / (vx[i] - vx[i + 1]) * h
                front_t.append(t_n - 0.5 * dt)
                front_x.append(fx)
                hist.row(time=t_n, kinetic_energy=kinetic_energy(model, v_before, state.node_v),
                         strain_energy=strain_energy(u_n, f_int), front_x=fx)
            if k % frame_every == 0 or k == n_steps:
                series.add(state)
            if k % 200 == 0:
                bar.advance(200, sim=f"{state.time:.3e} s")
    series.close()
    fem.explicit.check_finite(state)
    if np.isnan(arrival).any():
        raise InputError(f"fe-wave: the front did not reach every station within {t_end:.3g} s")
    slope, intercept = np.polyfit(arrival, station_x, 1)
    rel = abs(slope - theory) / theory
    _plot(outdir / "wave_front.png", np.array(front_t), np.array(front_x), arrival, station_x, theory, rise,
          slope, intercept, closed_form)
    _write_case(outdir / "case.toml", opts)
    return {
        "measured_speed": float(slope),
        "theory_speed": float(theory),
        "relative_error": float(rel),
        "closed_form": closed_form,
        "lateral": opts["lateral"],
        "elements": model.n_elems,
        "nodes": model.n_nodes,
        "elem_size": h,
        "dt": dt,
        "dt_critical": dt_crit,
        "safety": opts["safety"],
        "steps": n_steps,
        "rise_time": rise,
        "stations": len(station_x),
        "station_x": station_x.tolist(),
        "arrival_time": arrival.tolist(),
    }


def _plot(path, front_t, front_x, arrival, station_x, theory, rise, slope, intercept, closed_form) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ok = front_x > 0
    ax.plot(front_t[ok] * 1e3, front_x[ok], ".", ms=3, color="0.3", zorder=3,
            label="front (v = V/2) along the bar")
    ax.plot(arrival * 1e3, station_x, "o", mfc="none", label="station arrivals")
    t = np.linspace(0.0, max(arrival.max(), front_t.max() if len(front_t) else 0.0), 50)
    ax.plot(t * 1e3, theory * (t - rise / 2), "-", lw=1, label=f"closed form, c = {theory:.1f} m/s")
    ax.plot(t * 1e3, slope * t + intercept, "--", lw=1, label=f"fit, c = {slope:.1f} m/s")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("front position x [m]")
    ax.set_ylim(bottom=0.0)
    ax.set_title(closed_form, fontsize=8)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
