"""Generator configuration: joint-parameter distributions, poses, materials and the noise model.

Validated once at the edge (pydantic); the generator works with plain values. Named distributions
live as YAML files in ``weldgroove/configs/`` (``train.yaml``, ``test.yaml``); a user YAML given with
``--config`` is merged over the chosen distribution (nested keys override one by one).

Ranges are ``[low, high]`` pairs sampled uniformly (``[v, v]`` fixes a value).

Every value is checked when the config is made (``load_config``), not when a scene is drawn: each
range against the bounds of the geometry and scanner that use it (:data:`TJointDistribution.BOUNDS`,
:data:`VGrooveDistribution.BOUNDS`, ...), and the combinations that only fail together (the
β-limit of the joints' walls, the heel's ``min_wall_angle``, the pose jitter against the meshed
patch); the message names the dotted key and the allowed range (docs/simulator.md, "Configs").
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from importlib import resources
from pathlib import Path
from types import SimpleNamespace
from typing import ClassVar, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from .._yaml import safe_load
from ..geometry.tjoint import (
    MIN_FOLD_MARGIN,
    _fold,
    _largest_beta,
    _min_dihedral,
    max_wall_angle,
)
from ..sensor import ScannerSpec
from .noise import PRESETS, ReflectionConfig

__all__ = [
    "ConfigError",
    "GeneratorConfig",
    "TJointDistribution",
    "VGrooveDistribution",
    "builtin_configs",
    "builtin_distributions",
    "load_config",
]

Range = tuple[float, float]


class ConfigError(ValueError):
    """A generator config (YAML or override) is invalid; the message says which key and why."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _KeyError(ValueError):
    """A check across fields failed: names the key (relative to the model) and its value."""

    def __init__(self, key: str, value, message: str) -> None:
        super().__init__(message)
        self.key, self.value = key, value


def _check_range(v):
    lo, hi = v
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"range [{lo}, {hi}] must be finite")
    if hi < lo:
        raise ValueError(f"range [{lo}, {hi}] has high < low")
    return v


def _fmt(x: float) -> str:
    return f"{x:g}"


def _check_bounds(v, bounds):
    """``v`` (a range or a number) inside ``bounds`` = (low, high, why); an open end is written
    as ``("(", low)`` / ``(high, ")")``."""
    lo, hi, why = bounds
    lo_open, hi_open = isinstance(lo, tuple), isinstance(hi, tuple)
    lo_v = lo[1] if lo_open else lo
    hi_v = hi[0] if hi_open else hi
    vals = v if isinstance(v, tuple) else (v,)
    ok = all(
        (x > lo_v if lo_open else x >= lo_v) and (x < hi_v if hi_open else x <= hi_v) for x in vals
    )
    if not ok:
        if math.isinf(hi_v):
            span = f"be {'>' if lo_open else '>='} {_fmt(lo_v)}"
        else:
            span = (
                f"lie in {'(' if lo_open else '['}{_fmt(lo_v)}, {_fmt(hi_v)}"
                f"{')' if hi_open else ']'}"
            )
        raise ValueError(f"must {span}: {why}")
    return v


class _Bounded(_Model):
    """A model whose ranges are finite, ordered and inside the class's ``BOUNDS``."""

    BOUNDS: ClassVar[dict[str, tuple]] = {}

    @field_validator("*", mode="after")
    @classmethod
    def _ranges_ok(cls, v, info: ValidationInfo):
        if isinstance(v, tuple) and len(v) == 2:
            _check_range(v)
        elif isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"{v} is not a finite number")
        b = cls.BOUNDS.get(info.field_name)
        return _check_bounds(v, b) if b is not None else v


class TJointDistribution(_Bounded):
    """Distribution of T/Y joints and their groove preparation (mm, degrees)."""

    leg_diameter: Range = Field((600.0, 2000.0), description="leg outer diameter 2R")
    beta: Range = Field((0.3, 0.9), description="diameter ratio r/R")
    theta: Range = Field((60.0, 90.0), description="brace angle")
    brace_wall: Range = Field((12.0, 40.0), description="brace wall thickness t_b")
    eccentricity: Range = Field(
        (0.0, 0.0), description="brace axis offset e, as a fraction of R - r"
    )
    root_gap: Range = Field((1.5, 5.0), description="root opening g")
    root_face: Range = Field((0.0, 2.0), description="root face f")
    bead_width: Range = Field((3.0, 10.0), description="root bead width w_r")
    bead_width_variation: Range = Field((0.0, 1.0), description="w_r variation round the joint")
    bead_convexity: Range = Field((-0.5, 2.0), description="bead sagitta e_r (+ convex)")
    toe_radius: Range = Field((0.3, 1.5), description="bead toe blend radius ρ")
    min_toe_angle: Range = Field(
        (90.0, 90.0), description="least air-side angle of a convex bead at its toes"
    )
    bead_fill: Range = Field((0.2, 0.9), description="bead toe height on the bevel (fraction)")
    groove_bias: Range = Field((0.0, 1.0), description="groove angle inside its zone band")
    min_wall_angle: Range = Field((20.0, 20.0), description="least bevel-to-wall angle ε")
    waviness_amplitude: Range = Field((0.0, 0.25), description="bevel waviness amplitude")
    waviness_wavelength: Range = Field((6.0, 15.0), description="bevel waviness wavelength")
    waviness_seam_wavelength: Range = Field((30.0, 120.0), description="waviness along the seam")
    phi: Range = Field((0.0, 360.0), description="patch centre angle φ")

    INF: ClassVar[float] = math.inf
    #: Allowed range of each key: (low, high, why); ``("(", x)`` / ``(x, ")")`` are open ends.
    BOUNDS: ClassVar[dict[str, tuple]] = {
        # (A leg under 520 mm is meshed past its equator, 260 mm across the seam; that part is
        # flat and never in view: 0 of 150,000 leg hits off the cylinder at 300-400 mm.)
        "leg_diameter": (("(", 0.0), INF, "mm"),
        "beta": (("(", 0.0), (1.0, ")"), "r/R (its top is limited further by the brace wall)"),
        "theta": (15.0, 90.0, "TJointSpec's brace angle, degrees"),
        "brace_wall": (("(", 0.0), INF, "t_b, mm (drawn values above 0.45 r are cut to it)"),
        "eccentricity": (-1.0, 1.0, "a fraction of R - r, so that |e| + r < R"),
        "root_gap": (0.0, INF, "mm (drawn values above half the bead width are cut to it)"),
        "root_face": (0.0, INF, "mm (drawn values above half the wall are cut to it)"),
        "bead_width": (1.0, INF, "mm: GroovePrep needs the width minus its variation >= 1 mm"),
        "bead_width_variation": (0.0, INF, "mm"),
        "toe_radius": (0.0, INF, "mm"),
        "min_toe_angle": (0.0, (180.0, ")"), "degrees"),
        "bead_fill": (0.0, 1.0, "a fraction of the fill height"),
        "groove_bias": (0.0, 1.0, "a position inside the zone band"),
        "min_wall_angle": (0.0, (180.0, ")"), "degrees (its top is limited by the heel)"),
        "waviness_amplitude": (0.0, INF, "mm (its top is limited by the wavelength)"),
        "waviness_wavelength": (("(", 0.0), INF, "mm"),
        "waviness_seam_wavelength": (("(", 0.0), INF, "mm"),
    }

    @model_validator(mode="after")
    def _joints_buildable(self):
        # 1. the β limit (geometry.tjoint.saddle_fold_margin) over the whole box of joints
        R = 0.5 * np.linspace(*self.leg_diameter, 5)[:, None, None, None, None]
        b = np.linspace(*self.beta, 9)[None, :, None, None, None]
        r = R * b
        t_b = np.minimum(np.linspace(*self.brace_wall, 5)[None, None, :, None, None], 0.45 * r)
        e = np.linspace(*self.eccentricity, 5)[None, None, None, :, None] * (R - r) * 0.99
        g_hi = min(self.root_gap[1], 0.5 * self.bead_width[1])
        g = np.linspace(min(self.root_gap[0], g_hi), g_hi, 5)[None, None, None, None, :]
        margin = _fold(R, r, t_b, e, g)[0]
        if float(margin.min()) < MIN_FOLD_MARGIN:
            i = np.unravel_index(int(np.argmin(margin)), margin.shape)
            Rw, bw = float(np.broadcast_to(R, margin.shape)[i]), float(b.ravel()[i[1]])
            tw = float(np.broadcast_to(t_b, margin.shape)[i])
            ew = float(np.broadcast_to(e, margin.shape)[i])
            gw = float(g.ravel()[i[4]])
            if ew != 0.0 and float(_fold(Rw, Rw * bw, tw, 0.0, gw)[0]) >= MIN_FOLD_MARGIN:
                raise _KeyError(
                    "eccentricity", self.eccentricity,
                    f"a joint of this distribution cannot be simulated: at 2R = {2 * Rw:g} mm, "
                    f"beta = {bw:.3g}, t_b = {tw:.3g} mm and root gap {gw:.3g} mm an eccentricity "
                    f"of {ew:.3g} mm brings the brace's side to {abs(ew) + Rw * bw:.4g} mm of the "
                    f"leg's axis (R = {Rw:g}) and the normal sections fold back (or nearly) near the saddle "
                    f"(fold margin {float(margin[i]):.2f}, need >= {MIN_FOLD_MARGIN}; "
                    f"{float(_fold(Rw, Rw * bw, tw, 0.0, gw)[0]):.2f} without it): narrow "
                    "tjoint.eccentricity",
                )  # fmt: skip
            best = _largest_beta(Rw, tw, ew, gw)
            raise _KeyError(
                "beta", self.beta,
                f"a joint of this distribution cannot be simulated: at 2R = {2 * Rw:g} mm, beta "
                f"= {bw:.3g}, t_b = {tw:.3g} mm, e = {ew:.3g} mm and root gap {gw:.3g} mm the "
                f"normal sections fold back (or nearly) near the saddle (fold margin "
                f"{float(margin[i]):.2f}, need >= {MIN_FOLD_MARGIN}; "
                + (f"beta <= {best:.3f} there" if best else "no beta works there")
                + "): lower the top of tjoint.beta, tjoint.brace_wall or tjoint.root_gap, or "
                "raise tjoint.leg_diameter",
            )  # fmt: skip
        # 2. min_wall_angle at the smallest dihedral angle (the heel: θ, less with eccentricity)
        if self.eccentricity == (0.0, 0.0):
            psi_min = self.theta[0]  # ψ = θ at the heel is the least of a centred brace
        else:
            psi_min = min(
                _min_dihedral(SimpleNamespace(R=Rc, r=Rc * bc, theta=th, e=ef * Rc * (1 - bc) * 0.99))[0]
                for Rc in 0.5 * np.linspace(*self.leg_diameter, 3)
                for bc in np.linspace(*self.beta, 5)
                for th in np.linspace(*self.theta, 3)
                for ef in np.linspace(*self.eccentricity, 5)
            )  # fmt: skip
        most = float(max_wall_angle(psi_min))
        if self.min_wall_angle[1] > most:
            raise _KeyError(
                "min_wall_angle", self.min_wall_angle,
                f"must lie in [0, {most:.2f}] degrees: the joints' smallest dihedral angle, psi = "
                f"{psi_min:.2f} deg at the heel, leaves no groove for a larger bevel-to-wall angle",
            )  # fmt: skip
        # 3. the waviness: a face slope of at most 45 degrees
        slope = 2 * math.pi * self.waviness_amplitude[1] / self.waviness_wavelength[0]
        if slope > 1.0:
            raise _KeyError(
                "waviness_amplitude", self.waviness_amplitude,
                f"must lie in [0, {self.waviness_wavelength[0] / (2 * math.pi):.3g}] mm: "
                "2 pi amplitude / wavelength is the wavy face's largest slope, at most 1 (45 "
                "degrees) for a bevel with ripples",
            )  # fmt: skip
        return self


class VGrooveDistribution(_Bounded):
    """Distribution of V-groove butt joints (mm, degrees)."""

    thickness: Range = Field((8.0, 30.0), description="plate thickness t")
    bevel_angle: Range = Field((20.0, 35.0), description="bevel angle per plate (from vertical)")
    bevel_asymmetry: Range = Field((-3.0, 3.0), description="right minus left bevel angle")
    root_gap: Range = Field((0.0, 3.0), description="root gap b")
    root_face: Range = Field((0.0, 2.0), description="root face c")
    misalignment: Range = Field((-1.0, 1.0), description="right plate height offset m")
    bead_probability: float = Field(0.7, ge=0, le=1, description="share of joints with a root bead")
    bead_width_margin: Range = Field((1.0, 5.0), description="bead width minus the gap")
    bead_convexity: Range = Field((-0.3, 1.5), description="bead sagitta")
    toe_radius: Range = Field((0.3, 1.0), description="bead toe blend radius")
    min_toe_angle: Range = Field(
        (90.0, 90.0), description="least air-side angle of a convex bead at its toes"
    )

    INF: ClassVar[float] = math.inf
    #: Allowed range of each key (see :data:`TJointDistribution.BOUNDS`).
    BOUNDS: ClassVar[dict[str, tuple]] = {
        "thickness": (("(", 0.0), INF, "mm (its top is limited by the scanner's field)"),
        "bevel_angle": (5.0, 70.0, "VGrooveSpec's bevel angle, degrees from the vertical"),
        "root_gap": (0.0, INF, "mm"),
        "root_face": (0.0, INF, "mm (drawn values above 0.4 t are cut to it)"),
        "bead_width_margin": (("(", 0.5), INF, "mm: VGrooveSpec needs the bead 0.5 mm wider than "
                              "the gap"),
        "toe_radius": (0.0, INF, "mm"),
        "min_toe_angle": (0.0, (180.0, ")"), "degrees"),
    }  # fmt: skip

    @model_validator(mode="after")
    def _grooves_buildable(self):
        # Each plate's bevel, bevel_angle ∓ half the asymmetry, is clipped to VGrooveSpec's
        # [5, 70]° by the sampler; bevel_angle itself is checked against that range above.
        # The sampler clips m to half the wall below the root face, 0.5 (t - c) with
        # c = min(root_face, 0.4 t); a range beyond that for the thinnest plate and the largest
        # root face would be clipped silently.
        t0 = self.thickness[0]
        lim = 0.5 * (t0 - min(self.root_face[1], 0.4 * t0))
        m = max(abs(v) for v in self.misalignment)
        if m > lim:
            raise _KeyError(
                "misalignment", self.misalignment,
                f"|m| must be at most {lim:.3g} mm, half the thinnest plate's wall below its "
                f"largest root face (0.5 x ({t0:g} - {min(self.root_face[1], 0.4 * t0):g}) mm): "
                "larger offsets are clipped to it",
            )  # fmt: skip
        return self


class JitterConfig(_Bounded):
    """Pose jitter half-widths (see :class:`weldgroove.simulate.plan.PoseJitter`).

    The bounds that depend on the scanner and the patch (standoff, lateral, tilt and yaw) are
    checked by :class:`GeneratorConfig`."""

    standoff: float = Field(20.0, ge=0, description="mm")
    tilt: float = Field(5.0, ge=0, description="deg, about sensor x")
    roll: float = Field(8.0, ge=0, description="deg, about sensor y")
    yaw: float = Field(3.0, ge=0, description="deg, about sensor z")
    lateral: float = Field(5.0, ge=0, description="mm along sensor x")

    BOUNDS: ClassVar[dict[str, tuple]] = {
        "tilt": (0.0, (90.0, ")"), "degrees"),
        "roll": (
            0.0, 30.0, "degrees: the widest T-joint groove (60 deg) has its bisector 30 deg from "
            "both faces; a larger roll turns the optical axis out of any groove's wedge",
        ),
        "yaw": (0.0, (90.0, ")"), "degrees"),
    }  # fmt: skip


class MaterialJitter(_Bounded):
    """Per-scene multiplicative ranges applied to every surface's material."""

    albedo: Range = Field((0.7, 1.3))
    specular: Range = Field((0.6, 1.5))
    roughness: Range = Field((0.7, 1.4))

    BOUNDS: ClassVar[dict[str, tuple]] = {
        k: (0.0, math.inf, "a factor on the material's value")
        for k in ("albedo", "specular", "roughness")
    }


class ScanPlanConfig(_Model):
    """One whole joint scanned in steps (``--scan full|sector``)."""

    phi_start: float = Field(0.0, description="first angle, degrees")
    phi_end: float = Field(
        360.0,
        description="last angle, degrees (exclusive for a full turn); below phi_start the sector "
        "is scanned backwards; across the heel crown give e.g. -10 to 10",
    )
    scene_span: float = Field(40.0, gt=0, description="seam length served by one mesh patch, mm")
    jitter: JitterConfig = Field(
        JitterConfig(standoff=2.0, tilt=1.0, roll=1.0, yaw=0.5, lateral=1.0),
        description="robot tracking error along the scan",
    )


class GeneratorConfig(_Model):
    """Everything that decides a generated dataset (stored in the file as JSON)."""

    groove: Literal["tjoint", "vgroove"] = "tjoint"
    distribution: str = Field("train", description="name of the distribution")
    seed_salt: int = Field(
        0, description="mixed into every seed: disjoint streams per distribution"
    )
    poses_per_scene: int = Field(25, ge=1, le=1000, description="poses taken from one mesh")
    pose_spread: float = Field(15.0, ge=0, description="poses within ±this along the seam, mm")
    patch_half_length: float = Field(50.0, gt=10, description="mesh patch half length, mm")
    seam_step: float = Field(1.5, gt=0, description="section spacing along the seam, mm")
    view_fraction: Range = Field((0.4, 0.6), description="optical axis angle / groove angle")
    jitter: JitterConfig = JitterConfig()
    materials: dict[str, dict[str, float]] = Field(
        default_factory=dict, description="per-surface Material field overrides"
    )
    material_jitter: MaterialJitter = MaterialJitter()
    reflection: ReflectionConfig = ReflectionConfig()
    reflection_ranges: dict[str, Range] = Field(
        default_factory=dict,
        description="per-scene uniform draws of numeric ReflectionConfig fields, overriding "
        "`reflection` (domain randomisation of the noise model)",
    )
    tjoint: TJointDistribution = TJointDistribution()
    vgroove: VGrooveDistribution = VGrooveDistribution()
    scan: ScanPlanConfig = ScanPlanConfig()
    scanner: dict[str, float | int | str] = Field(
        default_factory=dict, description="ScannerSpec field overrides"
    )
    scenes_per_shard: int = Field(8, ge=1, description="scenes per shard file (resume granularity)")
    backend: Literal["raycast"] = "raycast"

    @field_validator("reflection_ranges", mode="after")
    @classmethod
    def _reflection_ranges_ok(cls, v: dict[str, Range]) -> dict[str, Range]:
        numeric = {
            name
            for name, f in ReflectionConfig.model_fields.items()
            if f.annotation in (float, int)
        }
        for name, rng in v.items():
            if name not in numeric:
                raise _KeyError(
                    name, rng,
                    f"{name!r} is not a numeric ReflectionConfig field; "
                    f"known: {', '.join(sorted(numeric))}",
                )  # fmt: skip
            try:
                _check_range(rng)
            except ValueError as exc:
                raise _KeyError(name, rng, str(exc)) from None
        return v

    @field_validator("view_fraction", mode="after")
    @classmethod
    def _view_inside_the_wedge(cls, v: Range) -> Range:
        _check_range(v)
        return _check_bounds(
            v, (("(", 0.0), (1.0, ")"), "the optical axis between the leg (0) and the bevel "
                "(1); outside the groove's wedge the laser meets one face from behind"),
        )  # fmt: skip

    @model_validator(mode="after")
    def _fits_scanner_and_patch(self):
        # the scanner itself, the materials and the noise ranges, as the scenes will use them
        defaults = ScannerSpec()
        for key, value in self.scanner.items():
            want = getattr(defaults, key, None)
            if isinstance(want, (int, float)) and not isinstance(want, bool):
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise _KeyError(f"scanner.{key}", value, "must be a number")
        try:
            spec = ScannerSpec(**self.scanner)
        except (TypeError, ValueError) as exc:
            raise _KeyError("scanner", self.scanner, str(exc)) from None
        from .materials import DEFAULT_MATERIALS

        for name, over in self.materials.items():
            if name not in DEFAULT_MATERIALS:
                raise _KeyError(
                    f"materials.{name}", over,
                    f"no surface {name!r}; known: {', '.join(sorted(DEFAULT_MATERIALS))}",
                )  # fmt: skip
            try:
                replace(DEFAULT_MATERIALS[name], **over)
            except (TypeError, ValueError) as exc:
                raise _KeyError(f"materials.{name}", over, str(exc)) from None
        base = self.reflection.model_dump()
        for name, rng in self.reflection_ranges.items():
            for end in rng:
                try:
                    ReflectionConfig.model_validate({**base, name: end})
                except ValidationError as exc:
                    raise _KeyError(
                        f"reflection_ranges.{name}", rng, exc.errors()[0]["msg"]
                    ) from None
        # the pose jitter: the aim point inside the scanner's range and field, and every
        # profile on the meshed patch (a tilted laser plane and a yawed line reach along the
        # seam: half the depth of field times tan(tilt), half the far field width times sin(yaw))
        depth = 0.5 * (spec.z_max - spec.z_min)
        half_far = 0.5 * spec.width_far
        slope = (spec.width_far - spec.width_near) / (spec.z_far - spec.z_near)
        half_mid = 0.5 * (spec.width_near + (spec.z_mid - spec.z_near) * slope)
        range_left = min(spec.z_mid - spec.z_min, spec.z_max - spec.z_mid)
        for where, jit, spread, half in (
            ("jitter", self.jitter, self.pose_spread, self.patch_half_length),
            (
                "scan.jitter", self.scan.jitter, 0.5 * self.scan.scene_span,
                max(self.patch_half_length, 0.5 * self.scan.scene_span + 30.0),
            ),
        ):  # fmt: skip
            if jit.standoff >= range_left:
                raise _KeyError(
                    f"{where}.standoff", jit.standoff,
                    f"must be below {range_left:g} mm: the aim point at z_mid = {spec.z_mid:g} "
                    f"+/- standoff must stay inside the scanner's range [{spec.z_min:g}, "
                    f"{spec.z_max:g}] mm",
                )  # fmt: skip
            if jit.lateral > half_mid:
                raise _KeyError(
                    f"{where}.lateral", jit.lateral,
                    f"must be at most {half_mid:.1f} mm, half the scanner's field width at z_mid: "
                    "farther off, the groove is out of view",
                )  # fmt: skip
            reach_t = depth * math.tan(math.radians(jit.tilt))
            reach_y = half_far * math.sin(math.radians(jit.yaw))
            if spread + reach_t + reach_y > half:
                key = (
                    "pose_spread" if where == "jitter" and spread >= half
                    else f"{where}.tilt" if reach_t >= reach_y else f"{where}.yaw"
                )  # fmt: skip
                what = "pose_spread" if where == "jitter" else "half the scan's scene_span"
                value = (
                    self.pose_spread if key == "pose_spread"
                    else getattr(jit, key.rsplit(".", 1)[-1])
                )  # fmt: skip
                raise _KeyError(
                    key, value,
                    f"the profiles would leave the meshed patch: {what} {spread:g} mm + "
                    f"{depth:g} x tan(tilt {jit.tilt:g}) + {half_far:g} x sin(yaw {jit.yaw:g}) "
                    f"= {spread + reach_t + reach_y:.1f} mm along the seam exceeds the patch half "
                    f"length {half:g} mm (patch_half_length)",
                )  # fmt: skip
        # a V-groove as wide as the field of view has no plates to see
        v = self.vgroove
        a = math.radians(v.bevel_angle[1] + 0.5 * max(abs(x) for x in v.bevel_asymmetry))
        top = 2 * v.thickness[1] * math.tan(a) + v.root_gap[1]
        if self.groove == "vgroove" and top > 2 * half_mid:
            raise _KeyError(
                "vgroove.thickness", v.thickness,
                f"the widest groove, 2 t tan(bevel) + gap = {top:.1f} mm, must fit the scanner's "
                f"field ({2 * half_mid:.1f} mm wide at z_mid)",
            )  # fmt: skip
        return self

    def to_json_dict(self) -> dict:
        return self.model_dump(mode="json")


def _deep_merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def _merge_layer(data: dict, layer: dict) -> dict:
    """Merge one config layer (a user file, a preset, overrides) over ``data``.

    A value the layer sets under ``reflection`` pins that field: a per-scene range inherited for
    it (the ``train`` distribution draws ``ghost_gain``, ``speckle_scale`` and ``bead_glow_mm``)
    is dropped, unless the same layer gives a range for it too; an explicit empty
    ``reflection_ranges: {}`` drops them all. Without this, ``reflection: {speckle_scale: 0}``
    over ``train`` still drew speckle from 1 to 3.
    """
    out = _deep_merge(data, layer)
    ranges = layer.get("reflection_ranges")
    if isinstance(ranges, dict) and not ranges:
        out["reflection_ranges"] = {}
    pinned = set(layer.get("reflection") or {}) - set(ranges or {})
    if pinned and isinstance(out.get("reflection_ranges"), dict):
        out["reflection_ranges"] = {
            k: v for k, v in out["reflection_ranges"].items() if k not in pinned
        }
    return out


def yaml_error(where: str, exc: Exception) -> str:
    """One line for a YAML parse error: ``file:line:column: not valid YAML (problem)``."""
    mark = getattr(exc, "problem_mark", None)
    at = f"{where}:{mark.line + 1}:{mark.column + 1}" if mark is not None else where
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"{at}: not valid YAML ({problem})"


def _read_yaml(text: str, where: str) -> dict:
    try:
        data = safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(yaml_error(where, exc)) from None
    if not isinstance(data, dict):
        raise ConfigError(
            f"{where}: expected a mapping at the top level, got {type(data).__name__}"
        )
    return data


def _yaml_names(*folder: str) -> list[str]:
    files = resources.files("weldgroove").joinpath("configs", *folder)
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".yaml"))


def builtin_distributions() -> list[str]:
    """Names of the YAML distributions shipped in ``weldgroove/configs``."""
    return _yaml_names()


#: Folders of shipped configs that ``--config`` takes by name (names are unique across them).
_CONFIG_FOLDERS = ("noise", "poses")


def builtin_configs() -> list[str]:
    """Names of the YAML files shipped in ``weldgroove/configs/noise`` and ``configs/poses`` that
    ``--config`` takes by name (``robust``: the noise model drawn from the calibrated default to
    beyond the ``heavy-reflection`` preset; ``matte``: no ghosts or bounces; ``wide``: scanner
    poses well beyond the default jitter)."""
    return sorted(n for folder in _CONFIG_FOLDERS for n in _yaml_names(folder))


def _config_text(config_file: str | Path) -> tuple[str, str]:
    """The text of a user config: a file, or else the name of a shipped one."""
    p = Path(config_file)
    if p.is_file():
        try:
            return p.read_text(encoding="utf-8"), str(p)
        except UnicodeDecodeError as exc:
            raise ConfigError(
                f"{p}: not a UTF-8 text file ({exc.reason} at byte {exc.start})"
            ) from None
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read ({exc.strerror or exc})") from None
    name = str(config_file)
    for folder in _CONFIG_FOLDERS:
        if name in _yaml_names(folder):
            path = resources.files("weldgroove").joinpath("configs", folder, f"{name}.yaml")
            return path.read_text(), f"configs/{folder}/{name}.yaml"
    raise ConfigError(
        f"{p}: config file not found (nor a shipped config; shipped: {', '.join(builtin_configs())})"
    )


def load_config(
    distribution: str = "train",
    config_file: str | Path | None = None,
    preset: str | None = None,
    overrides: dict | None = None,
) -> GeneratorConfig:
    """The generator config: a named distribution, then a user YAML (a file, or the name of one
    in :func:`builtin_configs`), then a noise preset, then explicit overrides (each merged over
    the previous).

    Raises
    ------
    ConfigError
        Unknown distribution or preset, unreadable YAML, or a value that fails validation (the
        message names the key).
    """
    names = builtin_distributions()
    if distribution not in names:
        raise ConfigError(f"unknown distribution {distribution!r}; known: {', '.join(names)}")
    text = resources.files("weldgroove").joinpath("configs", f"{distribution}.yaml").read_text()
    data = _read_yaml(text, f"configs/{distribution}.yaml")
    user, where = None, ""
    if config_file is not None:
        text, where = _config_text(config_file)
        user = _read_yaml(text, where)
        data = _merge_layer(data, user)
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
        data = _merge_layer(data, {"reflection": PRESETS[preset].model_dump(mode="json")})
    if overrides:
        data = _merge_layer(data, overrides)
    try:
        return GeneratorConfig(**data)
    except ValidationError as exc:
        msg = config_error_message(exc)
        err = exc.errors()[0]
        loc = tuple(err.get("loc", ()))
        cause = (err.get("ctx") or {}).get("error")
        if isinstance(cause, _KeyError):
            loc = (*loc, *str(cause.key).split("."))
        if user is not None and _holds(user, loc):
            msg = f"{where}: {msg}"  # the user's file set the offending key
        raise ConfigError(msg) from None


def _holds(data: object, loc: tuple) -> bool:
    """Whether the nested mapping ``data`` sets the key path ``loc`` (or its first part)."""
    if not loc or not isinstance(data, dict) or loc[0] not in data:
        return False
    return len(loc) == 1 or not isinstance(data[loc[0]], dict) or _holds(data[loc[0]], loc[1:])


def config_error_message(exc: ValidationError) -> str:
    """One line for the first error of a config: ``config key 'a.b': why (got value)``."""
    err = exc.errors()[0]
    loc = [str(x) for x in err["loc"]]
    cause = (err.get("ctx") or {}).get("error")
    msg, value = err["msg"], err.get("input")
    if isinstance(cause, _KeyError):
        loc, msg, value = [*loc, cause.key], str(cause), cause.value
    elif isinstance(cause, ValueError):
        msg = str(cause)  # without pydantic's "Value error, " prefix
    if isinstance(value, tuple):
        value = list(value)
    return f"config key {'.'.join(loc)!r}: {msg} (got {value!r})"
