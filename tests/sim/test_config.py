"""Generator configs are checked whole when loaded: every range against its geometric / scanner
bound, named by its dotted key, before a scene is drawn or a file written."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from weldgroove.cli import app
from weldgroove.simulate.config import ConfigError, load_config


@pytest.mark.parametrize("distribution", ["train", "test"])
@pytest.mark.parametrize("config", [None, "robust", "matte", "wide"])
@pytest.mark.parametrize("groove", ["tjoint", "vgroove"])
def test_every_shipped_config_passes(distribution, config, groove):
    load_config(distribution, config, overrides={"groove": groove})


@pytest.mark.parametrize(
    ("over", "key", "says"),
    [
        # the audit's cases: a scene-time error without the key, or junk data with exit 0
        ({"tjoint": {"theta": [100, 120]}}, "tjoint.theta", r"must lie in \[15, 90\]"),
        ({"view_fraction": [2, 3]}, "view_fraction", r"must lie in \(0, 1\).*from behind"),
        ({"view_fraction": [-1, -0.5]}, "view_fraction", r"must lie in \(0, 1\)"),
        ({"pose_spread": 60}, "pose_spread", r"= 75\.3 mm along the seam exceeds .* 50 mm"),
        ({"jitter": {"tilt": 80}}, "jitter.tilt", r"= 770\.2 mm along the seam"),
        # geometry
        ({"tjoint": {"beta": [0.3, 0.97]}}, "tjoint.beta", r"fold margin -0\.51.*beta <= 0\.934"),
        ({"tjoint": {"brace_wall": [12, 80]}}, "tjoint.beta", "fold margin"),
        ({"tjoint": {"leg_diameter": [0, 2000]}}, "tjoint.leg_diameter", r"must be > 0"),
        ({"tjoint": {"min_wall_angle": [20, 50]}}, "tjoint.min_wall_angle", r"\[0, 45\.00\]"),
        ({"tjoint": {"eccentricity": [0, 2]}}, "tjoint.eccentricity", r"\[-1, 1\]"),
        ({"tjoint": {"eccentricity": [-1, 1]}}, "tjoint.eccentricity", r"0\.50 without it"),
        ({"tjoint": {"bead_fill": [0.2, 1.5]}}, "tjoint.bead_fill", r"\[0, 1\]"),
        ({"tjoint": {"bead_width": [0.5, 10]}}, "tjoint.bead_width", ">= 1"),
        ({"tjoint": {"waviness_amplitude": [0, 2]}}, "tjoint.waviness_amplitude", r"\[0, 0\.955\]"),
        ({"tjoint": {"phi": [0, float("inf")]}}, "tjoint.phi", "finite"),
        ({"vgroove": {"bevel_angle": [20, 80]}}, "vgroove.bevel_angle", r"\[5, 70\]"),
        ({"vgroove": {"misalignment": [-5, 5]}}, "vgroove.misalignment", "at most 3 mm"),
        (
            {"vgroove": {"bead_width_margin": [0.2, 5]}},
            "vgroove.bead_width_margin",
            "must be > 0.5",
        ),
        (
            {"groove": "vgroove", "vgroove": {"thickness": [8, 90]}},
            "vgroove.thickness",
            r"136\.2 mm, must fit the scanner's field \(101\.2 mm",
        ),
        # scanner and poses
        ({"jitter": {"roll": 40}}, "jitter.roll", r"\[0, 30\]"),
        ({"scanner": {"z_min": "abc"}}, "scanner.z_min", "must be a number"),
        ({"jitter": {"yaw": 40}}, "jitter.yaw", "along the seam exceeds"),
        ({"jitter": {"standoff": 130}}, "jitter.standoff", "below 125 mm"),
        ({"jitter": {"lateral": 60}}, "jitter.lateral", r"at most 50\.6 mm"),
        ({"scan": {"jitter": {"tilt": 20}}}, "scan.jitter.tilt", "along the seam exceeds"),
        ({"scanner": {"z_min": 300}}, "scanner", "z_min < z_mid"),
        ({"materials": {"bevvel": {"albedo": 0.5}}}, "materials.bevvel", "no surface"),
        ({"material_jitter": {"albedo": [-1, 1]}}, "material_jitter.albedo", ">= 0"),
        ({"reflection_ranges": {"dropout_rate": [0, 2]}}, "reflection_ranges.dropout_rate", "1"),
    ],
)
def test_bad_values_are_refused_at_load_naming_key_and_range(over, key, says):
    with pytest.raises(ConfigError) as err:
        load_config("train", overrides=over)
    msg = str(err.value)
    assert msg.startswith(f"config key {key!r}: "), msg
    assert "\n" not in msg
    assert "Value error" not in msg
    assert re.search(says, msg), msg


def test_limits_are_the_geometry_s():
    """The checks sit where the geometry and the scanner put them: the `wide` jitter (tilt 10°,
    yaw 6°) reaches 45.9 of the 50 mm patch half length and passes; tilt 12° does not. The β
    limit is the largest β the worst joint of the box allows (R = 300, t_b = 40, g = 5: 0.934)."""
    from weldgroove.geometry.tjoint import _largest_beta

    wide = {"standoff": 30.0, "tilt": 10.0, "roll": 20.0, "yaw": 6.0, "lateral": 16.0}
    load_config("train", overrides={"jitter": wide})
    with pytest.raises(ConfigError, match=r"jitter\.tilt.*= 50\.7 mm"):
        load_config("train", overrides={"jitter": {**wide, "tilt": 12.0}})
    b = _largest_beta(300.0, 40.0, 0.0, 5.0)
    load_config("train", overrides={"tjoint": {"beta": [0.3, b - 1e-3]}})
    with pytest.raises(ConfigError, match=r"tjoint\.beta"):
        load_config("train", overrides={"tjoint": {"beta": [0.3, b + 2e-3]}})
    # a thinner wall or a larger leg buys a larger β
    load_config("train", overrides={"tjoint": {"beta": [0.3, 0.95], "leg_diameter": [1000, 2000]}})
    assert np.isfinite(b)


def test_cli_refuses_a_bad_config_in_one_line_and_writes_nothing(tmp_path):
    runner = CliRunner()
    for text, key in (
        ("tjoint:\n  theta: [100, 120]\n", "tjoint.theta"),
        ("view_fraction: [2, 3]\n", "view_fraction"),
        ("pose_spread: 80\n", "pose_spread"),
        ("jitter: {tilt: 80}\n", "jitter.tilt"),
        ("tjoint:\n  beta: [0.3, 0.99]\n", "tjoint.beta"),
    ):
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        out = tmp_path / "x.h5"
        res = runner.invoke(app, ["simulate", "--n", "5", "--out", str(out), "--config", str(bad)])
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert res.exit_code == 2, res.output
        assert len(lines) == 1 and lines[0].startswith(f"error: {bad}: config key {key!r}"), lines
        assert not out.exists() and not (tmp_path / "x.h5.parts").exists()


@pytest.mark.parametrize(
    "over",
    [
        # standard pipe legs (406, 457, 508 mm); beta up to 0.9 folds there (refused, above)
        {"tjoint": {"leg_diameter": [400, 400], "beta": [0.3, 0.85]}},
        {"tjoint": {"leg_diameter": [500, 800]}},
        {"vgroove": {"misalignment": [-3, 3]}},  # within 0.5 (t - c) = 3 mm at t = 8, c = 2
        {"vgroove": {"bevel_angle": [5, 30]}},  # each plate's bevel clipped to [5, 70] degrees
        {"vgroove": {"bevel_angle": [30, 70]}},
    ],
)
def test_plausible_configs_are_accepted(over):
    """Values the sampler and the geometry handle exactly are not refused."""
    load_config("train", overrides=over)


def test_a_key_given_twice_is_refused_with_its_line(tmp_path):
    """PyYAML would keep the last of two equal keys; a settings file that repeats one is refused."""
    f = tmp_path / "twice.yaml"
    f.write_text("reflection:\n  speckle_scale: 1.0\n  ghost_gain: 2.0\n  speckle_scale: 3.0\n")
    with pytest.raises(ConfigError, match=r"twice\.yaml:4:3: .*'speckle_scale' is given twice"):
        load_config("test", f)
