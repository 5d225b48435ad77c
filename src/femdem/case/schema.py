"""The case file schema (TOML), one pydantic model per section. SI units: m, kg, s, N, Pa, J; angles in degrees.

A case holds a DEM region (`[dem]`), an FE region (`[fem]`), both tied by a bridging domain (`[coupling]`), a
rigid impactor (`[impactor]`), kinematic supports (`[[supports]]`), outputs (`[output]`, with monitored points
`[[output.monitors]]`) and the run (`[run]`). Every key is typed and checked; an unknown key is rejected with a
suggestion. `docs/case-reference.md` is generated from this module (``python -m femdem.case.reference``), so the
field descriptions below are the user documentation.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

#: ``(x, y, z)`` [m] or [m/s]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Axis = Literal["x", "y", "z"]
AXES = {"x": 0, "y": 1, "z": 2}


def F(default=..., *, unit: str = "", doc: str, **constraints):
    """A documented field: `unit` and `doc` end up in docs/case-reference.md."""
    return Field(default, description=doc, json_schema_extra={"unit": unit}, **constraints)


class Section(BaseModel):
    """Base of every table: unknown keys rejected, no implicit conversion (``"1.5"`` is not a number), finite
    floats only (TOML allows ``inf`` and ``nan``)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=False)


class Region(Section):
    """A region of space. ``box`` (`lo`, `hi`), ``cylinder`` (`centre`, `axis`, `radius`, `length`), ``sphere``
    (`centre`, `radius`) or ``plane`` (`axis`, `value`; selection only, e.g. the nodes of a face). A point on the
    boundary is inside (within 1e-9 of the model size), so a box or plane through a mesh face selects its nodes."""

    shape: Literal["box", "cylinder", "sphere", "plane"] = F(doc="kind of region")
    lo: Vec3 | None = F(None, unit="m", doc="box: lower corner")
    hi: Vec3 | None = F(None, unit="m", doc="box: upper corner")
    centre: Vec3 | None = F(None, unit="m", doc="cylinder (middle of the axis), sphere: centre")
    radius: float | None = F(None, unit="m", doc="cylinder, sphere: radius", gt=0)
    axis: Axis | None = F(None, doc="cylinder: axis direction; plane: normal direction")
    length: float | None = F(None, unit="m", doc="cylinder: length along the axis", gt=0)
    value: float | None = F(None, unit="m", doc="plane: coordinate along `axis`")

    @model_validator(mode="after")
    def _keys_of_shape(self):
        need = {"box": ("lo", "hi"), "cylinder": ("centre", "axis", "radius", "length"),
                "sphere": ("centre", "radius"), "plane": ("axis", "value")}[self.shape]
        for key in need:
            if getattr(self, key) is None:
                raise CaseRuleError(key, None, f"is missing (a {self.shape} needs {', '.join(need)})")
        for key in ("lo", "hi", "centre", "radius", "axis", "length", "value"):
            if key not in need and getattr(self, key) is not None:
                raise CaseRuleError(key, getattr(self, key), f"is not a key of a {self.shape} "
                                    f"(a {self.shape} takes {', '.join(need)})")
        if self.shape == "box" and not all(h > l for l, h in zip(self.lo, self.hi)):
            raise CaseRuleError("hi", self.hi, "must be > lo on every axis")
        return self


class Packing(Section):
    """Where the spheres come from: a packing file, or a dense random packing generated in a region
    (`femdem.dem.packing.pack_region`, deterministic for given arguments)."""

    file: str | None = F(None, doc="packing file, one sphere per line `x y z r` [m] (the YADE text format); "
                                   "relative to the case file")
    region: Region | None = F(None, doc="region to pack (box, cylinder or sphere)")
    radius: float | None = F(None, unit="m", doc="mean sphere radius of a generated packing", gt=0)
    spread: float = F(0.3, doc="relative radius spread S: radii uniform in [R(1-S), R(1+S)]", ge=0, lt=1)
    seed: int = F(1, doc="random seed of the generated packing", ge=0)
    order: Literal["morton", "given"] = F("morton", doc="how the spheres are numbered in memory: `morton` along a "
                                          "space-filling curve (a faster step; outputs carry each sphere's `id`, "
                                          "its row in the file or the generator's order), `given` as they come")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.file is None) == (self.region is None):
            raise CaseRuleError("file", self.file, "give either `file` or `region` (with `radius`), not both")
        if self.region is not None:
            if self.radius is None:
                raise CaseRuleError("radius", None, "is missing (a generated packing needs a mean radius)")
            if self.region.shape == "plane":
                raise CaseRuleError("region.shape", "plane", "a packing region must be a box, cylinder or sphere")
        elif "radius" in self.model_fields_set or "spread" in self.model_fields_set or "seed" in self.model_fields_set:
            raise CaseRuleError("radius", self.radius, "radius, spread and seed only apply to a generated packing")
        return self


class DEM(Section):
    """The discrete element region: bonded spheres with the Hentz link law (docs/dem-law.md). Law parameters come
    from, in increasing priority: the built-in calibration of a C30/37-like concrete
    (`femdem.materials.builtin.DEFAULT_PARAMS`), the PARAMS.toml named by `params` (written by `femdem calibrate`),
    the keys given here. The values used are written into the output's case.toml."""

    packing: Packing = F(doc="the spheres")
    params: str | None = F(None, doc="PARAMS.toml from `femdem calibrate` (its `[dem]` table); relative to the "
                                     "case file")
    young_de: float | None = F(None, unit="Pa", doc="E_DE, contact modulus (not the macroscopic E)", gt=0)
    stiffness_ratio: float | None = F(None, doc="alpha = K_s/K_n (sets the macroscopic Poisson ratio)", ge=0, le=1)
    tensile_strength: float | None = F(None, unit="Pa", doc="t, local tensile strength", gt=0)
    cohesion: float | None = F(None, unit="Pa", doc="C_0, local cohesion", gt=0)
    friction_angle_deg: float | None = F(None, unit="deg", doc="phi_i, friction angle of intact links", ge=0, lt=90)
    contact_friction_angle_deg: float | None = F(None, unit="deg", doc="phi_c, friction angle of broken links and "
                                                 "new contacts", ge=0, lt=90)
    softening: float | None = F(None, doc="zeta, softening ductility: rupture at (1 + zeta) x the elastic limit",
                                gt=0)
    gamma: float | None = F(None, doc="interaction range: a link joins a and b when gamma (R_a + R_b) >= D_ab",
                            ge=1)
    rolling_stiffness: float | None = F(None, doc="beta_r of the moment transfer of intact links (0: free "
                                        "rotations)", ge=0)
    surface_factor: float | None = F(None, doc="c: the links between two spheres of the body's free-surface "
                                     "layer stand for c x their section (1: off; docs/dem-law.md)", ge=1)
    shear_softening: float | None = F(None, doc="zeta_s, the shear branch's ductility: the cohesion is gone at a "
                                      "plastic slip zeta_s C_0 S_int / K_s (default: zeta_s = `softening`)", gt=0)
    moment_limit: bool | None = F(None, doc="bound the moment transfer by the bond section's bending strength "
                                  "with its normal force, |M| <= R_min / 4 (F_lim - F_n): no moment at or past the "
                                  "tensile envelope (docs/dem-law.md)")
    rate_dependence: Literal["off", "mc2010", "mc2010-low"] | None = F(
        None, doc="strengths t and C_0 grow with each link's strain rate as the fib Model Code 2010's dynamic "
                  "increase factors: `mc2010` both branches, `mc2010-low` the power law only (docs/rate.md)")
    density: float | None = F(None, unit="kg/m^3", doc="concrete density; the DE density follows from the "
                              "packing's solid fraction", gt=0)
    damping: float = F(0.0, doc="Cundall local damping d (0 for dynamics, ~0.4 for quasi-static loading)", ge=0,
                       lt=1)
    contacts: bool = F(True, doc="detect new frictional contacts between unlinked spheres during the run")
    contact_skin: float = F(0.1, doc="Verlet skin of the contact search, relative to R_a + R_b", gt=0, le=1)
    initial_velocity: Vec3 = F([0.0, 0.0, 0.0], unit="m/s", doc="velocity of every sphere at t = 0")


class Pressure(Section):
    """A pressure on the boundary faces of the FE mesh whose nodes all lie in `region`."""

    region: Region = F(doc="faces with every node inside")
    pressure: float = F(unit="Pa", doc="amplitude; positive pushes into the body")
    history: Literal["constant", "smooth_step", "half_sine"] = F("constant", doc="time history: constant; "
                       "smooth_step (1 - cos(pi t/time))/2 then 1; half_sine sin(pi t/time) for t <= time, then 0")
    time: float | None = F(None, unit="s", doc="rise time (smooth_step) or duration (half_sine)", gt=0)

    @model_validator(mode="after")
    def _time(self):
        _check_history_time(self.history, self.time)
        return self


class FineBox(Section):
    """The part of a graded box mesh where the elements are `elem_size`."""

    lo: Vec3 = F(unit="m", doc="lower corner")
    hi: Vec3 = F(unit="m", doc="upper corner")


class FEBox(Section):
    """A structured hex8 (or tet4) box mesh: uniform, or graded (elements of `elem_size` in `fine`, growing by
    `growth` per element away from it up to `max_elem_size`: a large target around a small impact)."""

    lo: Vec3 = F(unit="m", doc="lower corner")
    hi: Vec3 = F(unit="m", doc="upper corner")
    elem_size: float = F(unit="m", doc="target element edge (counts rounded per axis); in a graded mesh, the "
                         "fine part's", gt=0)
    fine: FineBox | None = F(None, doc="a graded mesh's fine part, e.g. { lo = [...], hi = [...] } around the DE "
                             "core and its overlap")
    growth: float = F(1.2, doc="a graded mesh's ratio of neighbouring element sizes outside `fine`", ge=1.0, le=2.0)
    max_elem_size: float | None = F(None, unit="m", doc="a graded mesh's largest element edge (default 4 x "
                                    "elem_size)", gt=0)

    @model_validator(mode="after")
    def _sizes(self):
        if not all(h > l for l, h in zip(self.lo, self.hi)):
            raise CaseRuleError("hi", self.hi, "must be > lo on every axis")
        if self.fine is None:
            for key in ("growth", "max_elem_size"):
                if key in self.model_fields_set:
                    raise CaseRuleError(key, getattr(self, key), "only applies to a graded mesh (give `fine`)")
            return self
        f = self.fine
        if not all(lo <= a < b <= hi for lo, a, b, hi in zip(self.lo, f.lo, f.hi, self.hi)):
            raise CaseRuleError("fine", {"lo": list(f.lo), "hi": list(f.hi)},
                                "must lie inside the box, with hi > lo on every axis")
        if self.max_elem_size is not None and self.max_elem_size < self.elem_size:
            raise CaseRuleError("max_elem_size", self.max_elem_size, f"must be ≥ elem_size {self.elem_size:g}")
        return self


class FEM(Section):
    """The finite element region: linear elastic, small strain, lumped mass, explicit (docs/fem.md)."""

    mesh: str | None = F(None, doc="mesh file read by meshio (gmsh .msh, .vtu, Abaqus .inp, ...); relative to the "
                                   "case file")
    box: FEBox | None = F(None, doc="or a structured box mesh")
    element: Literal["hex8", "tet4"] = F("hex8", doc="element of a box mesh (tet4: 6 per cube)")
    incompatible_modes: bool = F(False, doc="hex8 with Wilson-Taylor incompatible modes, condensed per element: "
                                 "exact in pure bending, for members with few elements through their depth "
                                 "(docs/fem.md)")
    young: float = F(30e9, unit="Pa", doc="Young's modulus E", gt=0)
    poisson: float = F(0.2, doc="Poisson's ratio nu", ge=0, lt=0.5)
    density: float = F(2400.0, unit="kg/m^3", doc="mass density rho", gt=0)
    damping_mass: float = F(0.0, unit="1/s", doc="Rayleigh mass-proportional damping a (C = a M + b K)", ge=0)
    damping_stiffness: float = F(0.0, unit="s", doc="Rayleigh stiffness-proportional damping b", ge=0)
    initial_velocity: Vec3 = F([0.0, 0.0, 0.0], unit="m/s", doc="velocity of every node at t = 0")
    pressure: list[Pressure] = F([], doc="pressure loads `[[fem.pressure]]`")

    @model_validator(mode="after")
    def _one_mesh(self):
        if (self.mesh is None) == (self.box is None):
            raise CaseRuleError("mesh", self.mesh, "give either `mesh` (a file) or `box`, not both")
        if self.mesh is not None and "element" in self.model_fields_set:
            raise CaseRuleError("element", self.element, "only applies to a box mesh (a file sets its own)")
        if self.incompatible_modes and self.box is not None and self.element != "hex8":
            raise CaseRuleError("incompatible_modes", True, f"only for hex8 elements (element = {self.element})")
        return self


class Velocity(Section):
    """Prescribed velocity components (omit a component to leave it free)."""

    x: float | None = F(None, unit="m/s", doc="x component")
    y: float | None = F(None, unit="m/s", doc="y component")
    z: float | None = F(None, unit="m/s", doc="z component")


class Support(Section):
    """Kinematic support `[[supports]]`: the spheres (centre inside) and FE nodes inside `region` are held
    (`fixed` components, zero velocity) or driven (`velocity` components, times the `history`)."""

    name: str = F("", doc="label in history.csv and messages (default support0, support1, ...)")
    region: Region = F(doc="what it holds")
    fixed: list[Axis] = F([], doc='components held at zero velocity, e.g. ["x", "y", "z"] (clamped) or ["y"]')
    velocity: Velocity = F(Velocity(), doc="prescribed velocity components")
    history: Literal["constant", "smooth_step", "half_sine"] = F("constant", doc="time history of `velocity` "
                       "(as for [[fem.pressure]])")
    time: float | None = F(None, unit="s", doc="rise time (smooth_step) or duration (half_sine)", gt=0)
    applies_to: Literal["all", "dem", "fem"] = F("all", doc="which regions it acts on")

    @model_validator(mode="after")
    def _components(self):
        driven = [a for a in "xyz" if getattr(self.velocity, a) is not None]
        if len(set(self.fixed)) != len(self.fixed):
            raise CaseRuleError("fixed", self.fixed, "a component is listed twice")
        both = sorted(set(driven) & set(self.fixed))
        if both:
            raise CaseRuleError("velocity", both[0], "component is both fixed and driven")
        if not driven and not self.fixed:
            raise CaseRuleError("fixed", self.fixed, "a support must fix or drive at least one component")
        _check_history_time(self.history, self.time)
        return self


class Adaptive(Section):
    """The DE core grows with the damage (docs/adaptive.md): every `interval` steps, the FE elements whose largest
    principal stress passes `threshold` x f_t (f_t as for `coupling.stress_warning`), and `buffer` element layers
    around them, become bonded spheres of the packing, which must cover the body where the core may grow (a
    `[dem.packing]` of the whole structure). The overlap is rebuilt around the grown core. Needs a mesh of
    axis-aligned hex8 boxes (`fem.box`, or a structured mesh file)."""

    enabled: bool = F(True, doc="grow the DE core during the run (the table's presence turns it on)")
    threshold: float = F(1.0, doc="an element converts when its largest principal stress passes threshold x the "
                                  "strength (`strength`), `lookahead` intervals ahead", gt=0, le=1)
    buffer: int = F(1, doc="element layers converted around the triggering elements (the new overlap then lies in "
                           "concrete still below the threshold)", ge=0)
    interval: int = F(20, doc="steps between two checks of the FE stresses", ge=1)
    strength: Literal["tensile", "flexural"] = F(
        "tensile", doc="the strength the threshold is a fraction of: the concrete's tensile strength f_t "
        "(`coupling.tensile_strength`, else the calibration's), or its flexural tensile strength for a plate or "
        "beam of depth `depth`, max(1.6 - h/1 m, 1) f_t (EN 1992-1-1 3.1.8(1); 1.52 f_t for 80 mm)")
    depth: float | None = F(None, unit="m", doc="member depth for `strength = \"flexural\"` (default: the FE "
                            "mesh's extent along the impactor's velocity, else its smallest extent)", gt=0)
    lookahead: float = F(1.0, doc="the stress compared with the threshold is the largest principal stress "
                                  "extrapolated this many intervals ahead at its rise over the last interval "
                                  "(0: the stress now; 1: it converts before it passes the threshold by the next "
                                  "check)", ge=0)


class Coupling(Section):
    """The bridging domain between `[dem]` and `[fem]` (docs/coupling.md): the DE core is `region`; the FE mesh
    keeps the elements outside it; the overlap is `layers` element layers around the core, where
    alpha goes linearly from 0 (DE side) to 1 (FE side) and every sphere is tied to the FE field by Lagrange
    multipliers. The spheres of `[dem.packing]` beyond the overlap are dropped, so one packing of the whole
    structure serves the coupled and the pure-DEM model."""

    region: Region | None = F(None, doc="the DE core (box, cylinder or sphere); default with an `[impactor]`: a "
                              "box through the FE mesh's thickness along the impact direction, centred under "
                              "the impactor, of half-width `core_factor` x (impactor radius + thickness)")
    core_factor: float = F(1.0, doc="size of the default core region (see `region`)", gt=0)
    layers: int = F(2, doc="FE element layers across the overlap (0: tie the interface spheres to the FE faces)",
                    ge=0)
    multiplier: Literal["exact", "diagonal", "relaxed", "relaxed_diagonal", "penalty", "penalty_min"] = F(
        "exact", doc="how the multipliers are solved (docs/coupling.md §4)")
    relaxation: float | None = F(None, doc="r of the relaxed and penalty variants (default: the number of DE "
                                 "layers across the overlap)", ge=1)
    relaxation_step: float = F(0.8, doc="the fraction of the DE critical step at which `relaxation` holds (see "
                                 "`relaxation_keep`)", gt=0, le=1)
    relaxation_keep: Literal["stiffness", "time", "step"] = F(
        "step", doc="what r keeps at a step dt other than `relaxation_step` x the DE critical step dt_crit: r "
        "itself at every step (`step`: the seed's rule, what the overlap absorbs then moves with dt), the "
        "relaxation's penalty stiffness (`stiffness`: r (f dt_crit / dt)^2, which moves it least: "
        "docs/coupling.md §4) or its decay time (`time`: r f dt_crit / dt)")
    relaxation_profile: Literal["uniform", "linear"] = F(
        "uniform", doc="how r varies across the overlap: `uniform` (the seed), or `linear`, from 2 r - 1 at the DE "
        "edge to 1 at the FE edge, the same mean (less spurious reflection: docs/coupling.md §9)")
    rotations: bool = F(True, doc="tie the sphere rotations to 1/2 curl u as well as the translations")
    substeps: int | Literal["auto"] = F(1, doc="DE steps per FE step m: the FE forces are computed every m steps "
                                        "and applied as an impulse of m dt (docs/coupling.md §3a); `auto`: the "
                                        "largest m with m dt within run.dt_safety x the FE critical step; 1: one "
                                        "step for both")
    floor: float = F(1e-3, doc="floor of the weights alpha and 1 - alpha (no mass vanishes)", gt=0, lt=0.5)
    stress_warning: bool = F(True, doc="warn when an FE element's largest principal stress passes the concrete "
                             "tensile strength of the DE law's calibration (the DE core is too small)")
    tensile_strength: float | None = F(None, unit="Pa", doc="macroscopic f_t for that warning (default: the "
                                       "achieved f_t of `dem.params`' calibration, else 3.2e6, the built-in "
                                       "calibration's target)", gt=0)
    adaptive: Adaptive | None = F(None, doc="grow the DE core where the FE stresses approach f_t "
                                  "(`[coupling.adaptive]`; off without the table)")

    @model_validator(mode="before")
    @classmethod
    def _substeps(cls, data):
        from femdem.coupling.solver import check_substeps

        m = data.get("substeps", 1) if isinstance(data, dict) else 1
        try:
            check_substeps(m)
        except ValueError as exc:
            raise CaseRuleError("substeps", m, str(exc)) from None
        return data


class Impactor(Section):
    """A rigid impactor hitting the spheres (contact law: docs/impactor.md) and, where it can reach them, the FE
    surface nodes (penalty, same law with the element size as the sphere radius): a sphere (a rock, a ball; give
    `radius`), an ogive-nosed projectile (a hard missile; give `diameter`, `length`, `crh`) or an axis-aligned box
    (a drop weight's flat striking face; give `size`). Give `mass` or `density`."""

    shape: Literal["sphere", "ogive", "box"] = F("sphere", doc="impactor shape: `sphere`, `ogive` (a tangent-ogive "
                                                 "nose on a cylindrical shank, flying along its velocity, no yaw) or "
                                                 "`box` (axis-aligned, flat faces, translating only)")
    radius: float | None = F(None, unit="m", doc="radius (sphere)", gt=0)
    size: Vec3 | None = F(None, unit="m", doc="the box's full sizes along x, y, z (box)")
    diameter: float | None = F(None, unit="m", doc="shank diameter d (ogive)", gt=0)
    length: float | None = F(None, unit="m", doc="total length, tip to rear face (ogive)", gt=0)
    crh: float = F(3.0, doc="caliber-radius-head: the nose's ogive radius over d (ogive; 0.5 is a hemisphere)",
                   ge=0.5)
    mass: float | None = F(None, unit="kg", doc="mass", gt=0)
    density: float | None = F(None, unit="kg/m^3", doc="or the density (mass = density x the shape's volume)", gt=0)
    position: Vec3 = F(unit="m", doc="the sphere's centre, the ogive's tip, the box's centre, at t = 0 (must not "
                       "overlap the target)")
    velocity: Vec3 = F(unit="m/s", doc="velocity at t = 0 (must point towards the target)")
    law: Literal["linear", "hertz"] = F("hertz", doc="normal contact law")
    young: float = F(50e9, unit="Pa", doc="impactor Young's modulus (Hertz law)", gt=0)
    poisson: float = F(0.25, doc="impactor Poisson's ratio (Hertz law)", ge=0, lt=0.5)
    friction: float = F(0.5, doc="Coulomb friction coefficient mu", ge=0)
    shear_ratio: float = F(0.2, doc="tangential / normal contact stiffness", ge=0, le=1)

    @model_validator(mode="after")
    def _mass(self):
        if (self.mass is None) == (self.density is None):
            raise CaseRuleError("mass", self.mass, "give either `mass` or `density`, not both")
        given = {key for key in ("radius", "diameter", "length", "size") if getattr(self, key) is not None}
        need = {"sphere": {"radius"}, "ogive": {"diameter", "length"}, "box": {"size"}}[self.shape]
        a = "an" if self.shape == "ogive" else "a"
        for key in sorted(given - need):
            raise CaseRuleError(key, getattr(self, key), f"is not a key of {a} {self.shape} impactor ({a} "
                                f"{self.shape} has {' and '.join(f'`{k}`' for k in sorted(need))})")
        for key in sorted(need - given):
            raise CaseRuleError(key, None, f"{a} {self.shape} impactor needs its `{key}`")
        if self.shape == "box" and not all(v > 0 for v in self.size):
            raise CaseRuleError("size", list(self.size), "every size of the box must be > 0")
        if self.shape == "ogive":
            from femdem.contact.ogive import nose_length

            ln = nose_length(self.diameter, self.crh)
            if self.length < ln:
                raise CaseRuleError("length", self.length, f"must be at least the nose length {ln:.4g} m "
                                    f"(diameter {self.diameter:g} m, crh {self.crh:g})")
            if not any(self.velocity):
                raise CaseRuleError("velocity", list(self.velocity), "an ogive flies along its velocity: give one")
        return self

    @property
    def section_radius(self) -> float:
        """The sphere's radius, the ogive's shank radius, half the box's largest size [m]."""
        if self.shape == "box":
            return 0.5 * max(self.size)
        return self.radius if self.shape == "sphere" else 0.5 * self.diameter

    @property
    def total_mass(self) -> float:
        import math

        if self.mass is not None:
            return self.mass
        if self.shape == "sphere":
            return self.density * 4.0 / 3.0 * math.pi * self.radius ** 3
        if self.shape == "box":
            return self.density * math.prod(self.size)
        from femdem.contact.ogive import ogive_volume

        return self.density * ogive_volume(self.diameter, self.length, self.crh)


class Steel(Section):
    """Reinforcing steel `[reinforcement.steel]`: elastic-plastic with linear hardening and rupture
    (docs/reinforcement.md). Defaults: B500B."""

    young: float = F(200e9, unit="Pa", doc="Young's modulus E_s", gt=0)
    yield_strength: float = F(500e6, unit="Pa", doc="yield stress f_y", gt=0)
    hardening: float = F(2e9, unit="Pa", doc="plastic tangent modulus H (less than `young`)", ge=0)
    rupture_strain: float = F(0.075, doc="total strain at rupture in tension (more than the yield strain "
                              "`yield_strength` / `young`)", gt=0)
    density: float = F(7850.0, unit="kg/m^3", doc="density", gt=0)


class Bond(Section):
    """Steel-concrete bond `[reinforcement.bond]` between a bar and the DE spheres around it
    (docs/reinforcement.md); in the FE region the bars are embedded (perfect bond)."""

    strength: float | None = F(None, unit="Pa", doc="bond strength tau_max (default: 2.5 sqrt(f_c / 1 MPa) MPa, "
                               "fib Model Code 2010 Table 6.1-1, ribbed bars, pull-out failure, good bond)", gt=0)
    slip: float = F(1.0e-3, unit="m", doc="slip s_1 at tau_max (sets the bond stiffness tau_max / s_1)", gt=0)
    plateau_slip: float = F(2.0e-3, unit="m", doc="slip s_2 where the plateau at tau_max ends (at least `slip`)",
                            gt=0)
    rib_spacing: float = F(0.6, doc="clear rib spacing relative to the bar diameter: the slip s_3 where the bond "
                           "stress has fallen to 0.4 tau_max", gt=0)
    rib_height: float = F(0.07, doc="the ribs' height relative to the bar diameter: the bond holds less as the "
                          "concrete moves off the bar and is lost at that gap", gt=0)
    gamma: float | None = F(None, doc="a sphere is bonded when its centre lies within gamma (bar radius + sphere "
                            "radius) of the bar's axis (default: the DE law's gamma)", ge=1)


class Bar(Section):
    """One straight bar `[[reinforcement.bars]]`."""

    start: Vec3 = F(unit="m", doc="one end of the bar's axis")
    end: Vec3 = F(unit="m", doc="the other end")
    diameter: float = F(unit="m", doc="bar diameter", gt=0)
    name: str | None = F(None, doc="label in messages")


class Layer(Section):
    """A layer of parallel bars `[[reinforcement.layers]]` across the body (the FE mesh's bounding box, or the
    packing's): a mesh of bars is two layers, one per direction."""

    direction: Axis = F(doc="direction of the bars")
    normal: Axis = F(doc="normal of the layer's plane")
    value: float = F(unit="m", doc="coordinate of the plane along `normal` (the bars' axes)")
    spacing: float = F(unit="m", doc="distance between neighbouring bars", gt=0)
    diameter: float = F(unit="m", doc="bar diameter", gt=0)
    cover: float = F(unit="m", doc="at least this from the body's faces to the bars' ends and to the outer bars' "
                     "axes (the bars lie `spacing` apart, centred across the body; measured to the axis, not the "
                     "bar's surface)", ge=0)
    name: str | None = F(None, doc="label in messages")


class Reinforcement(Section):
    """Steel reinforcement `[reinforcement]` (docs/reinforcement.md): bars given one by one (`bars`) or as layers
    (`layers`), cut into truss segments; embedded in the FE elements, bonded to the spheres in the DE region,
    where the spheres whose centre lies inside a bar are removed."""

    steel: Steel = F(Steel(), doc="the steel law")
    bond: Bond = F(Bond(), doc="the bond law in the DE region")
    bars: list[Bar] = F([], doc="single bars `[[reinforcement.bars]]`")
    layers: list[Layer] = F([], doc="layers of bars `[[reinforcement.layers]]`")
    segment: float | None = F(None, unit="m", doc="target segment length (default: each bar's diameter)", gt=0)
    compressive_strength: float | None = F(None, unit="Pa", doc="the concrete's f_c for the default bond strength "
                                           "(default: the achieved f_c of `dem.params`' calibration, else 38e6, the "
                                           "built-in calibration's target)", gt=0)

    @model_validator(mode="after")
    def _some_bars(self):
        if not self.bars and not self.layers:
            raise CaseRuleError("bars", None, "is missing (give `[[reinforcement.bars]]` or `[[reinforcement.layers]]`)")
        return self


class Monitor(Section):
    """A monitored point `[[output.monitors]]`: its displacement in history.csv (`NAME_disp_x`, ...). In the DE
    region, the mean displacement of the spheres whose centre lies within `radius` of the point; in the FE region
    the field interpolated at the point."""

    name: str = F(doc="label of the history columns")
    point: Vec3 = F(unit="m", doc="where")
    radius: float | None = F(None, unit="m", doc="DE averaging radius (default: 1.5 mean sphere diameters)", gt=0)


class Output(Section):
    """What is written into the output folder (see docs/user-guide.md, "Outputs")."""

    interval: float | None = F(None, unit="s", doc="simulated time between ParaView frames (default: "
                               "run.duration / frames)", gt=0)
    frames: int = F(20, doc="number of frames when `interval` is not given (plus the one at t = 0)", ge=1)
    history_interval: float | None = F(None, unit="s", doc="simulated time between rows of history.csv "
                                       "(default: interval / 10); also the period of the NaN/energy check", gt=0)
    particles: bool = F(True, doc="write particles.pvd (spheres as points)")
    links: bool = F(False, doc="write links.pvd (links as line cells; they are many)")
    fe: bool = F(True, doc="write fe.pvd (the FE mesh)")
    monitors: list[Monitor] = F([], doc="monitored points `[[output.monitors]]`")


class Run(Section):
    """The time loop (docs/user-guide.md, "Runs")."""

    duration: float = F(unit="s", doc="simulated time to reach", gt=0)
    dt: float | None = F(None, unit="s", doc="time step by hand; must not exceed the stable limit (default: "
                         "dt_safety x the stable limit)", gt=0)
    dt_safety: float = F(0.8, doc="safety factor on the stable time step", gt=0, le=1)
    checkpoint_every: int = F(10000, doc="steps between checkpoints (0: only at the end and on Ctrl-C)", ge=0)
    energy_growth: float = F(100.0, doc="runaway check: a region's energy may grow by at most this factor "
                             "between two history rows (above its largest value so far)", gt=1)
    gravity: Vec3 = F([0.0, 0.0, 0.0], unit="m/s^2", doc="gravity acting on every region and the impactor "
                      "(applied from t = 0: the structure is not pre-stressed by its weight)")
    stop_when_impactor_stops: bool = F(False, doc="end the run at the first history row where the impactor's "
                                       "velocity along its initial direction is at most `stop_speed` (a projectile "
                                       "at rest or rebounding: the depth of penetration reached); needs an "
                                       "[impactor]")
    stop_speed: float = F(0.0, unit="m/s", doc="with `stop_when_impactor_stops`: the speed along the initial "
                          "direction below which the impactor counts as stopped", ge=0)


class Case(Section):
    """A femdem case. At least one of `[dem]`, `[fem]`; both need `[coupling]`."""

    dem: DEM | None = F(None, doc="the DEM region")
    fem: FEM | None = F(None, doc="the FE region")
    coupling: Coupling | None = F(None, doc="the bridging domain (with both `[dem]` and `[fem]`)")
    impactor: Impactor | None = F(None, doc="a rigid impactor (needs `[dem]`)")
    reinforcement: Reinforcement | None = F(None, doc="steel bars in the concrete")
    supports: list[Support] = F([], doc="kinematic supports `[[supports]]`")
    output: Output = F(Output(), doc="outputs")
    run: Run = F(doc="the time loop")

    @model_validator(mode="after")
    def _regions(self):
        if self.dem is None and self.fem is None:
            raise CaseRuleError("dem", None, "a case needs a [dem] or a [fem] section (or both)")
        if self.run.stop_when_impactor_stops and self.impactor is None:
            raise CaseRuleError("run.stop_when_impactor_stops", True, "needs an [impactor]")
        if self.dem is not None and self.fem is not None and self.coupling is None:
            raise CaseRuleError("coupling", None, "is missing ([dem] and [fem] together are tied by a [coupling] "
                                "section)")
        if self.coupling is not None and (self.dem is None or self.fem is None):
            raise CaseRuleError("coupling", "", "needs both a [dem] and a [fem] section")
        if self.impactor is not None and self.dem is None:
            raise CaseRuleError("impactor", "", "needs a [dem] section (the impactor hits the spheres)")
        if self.coupling is not None and self.coupling.region is None and self.impactor is None:
            raise CaseRuleError("coupling.region", None, "is missing (the default core needs an [impactor])")
        if self.coupling is not None and self.coupling.region is not None and self.coupling.region.shape == "plane":
            raise CaseRuleError("coupling.region.shape", "plane", "the DE core must be a box, cylinder or sphere")
        for k, s in enumerate(self.supports):
            if s.applies_to == "dem" and self.dem is None or s.applies_to == "fem" and self.fem is None:
                raise CaseRuleError(f"supports.{k}.applies_to", s.applies_to, f"the case has no [{s.applies_to}]")
        return self


class CaseRuleError(ValueError):
    """A rule across keys of one table; `key` is relative to the table being validated."""

    def __init__(self, key: str, value, rule: str):
        super().__init__(rule)
        self.key, self.value, self.rule = key, value, rule


def _check_history_time(history: str, time):
    if history != "constant" and time is None:
        raise CaseRuleError("time", None, f"is missing (history = {history} needs it)")
    if history == "constant" and time is not None:
        raise CaseRuleError("time", time, "only applies to history = smooth_step or half_sine")
