"""Generator configuration: joint-parameter distributions, poses, materials and the noise model.

Validated once at the edge (pydantic); the generator works with plain values. Named distributions
live as YAML files in ``weldgroove/configs/`` (``train.yaml``, ``test.yaml``); a user YAML given with
``--config`` is merged over the chosen distribution (nested keys override one by one).

Ranges are ``[low, high]`` pairs sampled uniformly (``[v, v]`` fixes a value).
"""

from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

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


def _check_range(v):
    lo, hi = v
    if hi < lo:
        raise ValueError(f"range [{lo}, {hi}] has high < low")
    return v


class TJointDistribution(_Model):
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

    @field_validator("*", mode="after")
    @classmethod
    def _ranges_ok(cls, v):
        return _check_range(v) if isinstance(v, tuple) and len(v) == 2 else v


class VGrooveDistribution(_Model):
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

    @field_validator("*", mode="after")
    @classmethod
    def _ranges_ok(cls, v):
        return _check_range(v) if isinstance(v, tuple) and len(v) == 2 else v


class JitterConfig(_Model):
    """Pose jitter half-widths (see :class:`weldgroove.simulate.plan.PoseJitter`)."""

    standoff: float = Field(20.0, ge=0, description="mm")
    tilt: float = Field(5.0, ge=0, description="deg, about sensor x")
    roll: float = Field(8.0, ge=0, description="deg, about sensor y")
    yaw: float = Field(3.0, ge=0, description="deg, about sensor z")
    lateral: float = Field(5.0, ge=0, description="mm along sensor x")


class MaterialJitter(_Model):
    """Per-scene multiplicative ranges applied to every surface's material."""

    albedo: Range = Field((0.7, 1.3))
    specular: Range = Field((0.6, 1.5))
    roughness: Range = Field((0.7, 1.4))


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
                raise ValueError(
                    f"reflection_ranges: {name!r} is not a numeric ReflectionConfig field; "
                    f"known: {', '.join(sorted(numeric))}"
                )
            _check_range(rng)
        return v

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
        data = yaml.safe_load(text) or {}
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
    if config_file is not None:
        text, where = _config_text(config_file)
        data = _merge_layer(data, _read_yaml(text, where))
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
        data = _merge_layer(data, {"reflection": PRESETS[preset].model_dump(mode="json")})
    if overrides:
        data = _merge_layer(data, overrides)
    try:
        return GeneratorConfig(**data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(x) for x in err["loc"])
        raise ConfigError(f"config key {loc!r}: {err['msg']} (got {err.get('input')!r})") from None
