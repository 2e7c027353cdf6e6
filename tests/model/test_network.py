"""The Table I network: layer-by-layer parameter counts and shapes."""

from __future__ import annotations

import subprocess
import sys

import pytest

torch = pytest.importorskip("torch")

from weldgroove.model import GrooveCNN  # noqa: E402

TABLE_I = [
    ("conv1", 248),
    ("bn1", 16),
    ("conv2", 400),
    ("bn2", 32),
    ("conv3", 1568),
    ("bn3", 64),
    ("conv4", 6208),
    ("bn4", 128),
    ("conv5", 24704),
    ("bn5", 256),
    ("conv6", 98560),
    ("bn6", 512),
    ("fc1", 102500),
    ("fc2", 1010),
]


def test_parameter_counts_match_table_i_layer_by_layer():
    model = GrooveCNN(num_points=5)
    assert model.layer_table() == TABLE_I
    assert sum(p.numel() for p in model.parameters()) == 236_206


def test_output_shapes_of_each_block_match_table_i():
    model = GrooveCNN(num_points=5).eval()
    x = torch.zeros(3, 3, 128)
    shapes = {}
    hooks = [
        getattr(model, name).register_forward_hook(
            lambda _m, _i, out, name=name: shapes.__setitem__(name, tuple(out.shape))
        )
        for name, _ in TABLE_I
    ]
    y = model(x)
    for h in hooks:
        h.remove()
    assert y.shape == (3, 10)
    assert shapes["conv1"] == (3, 8, 128)
    assert shapes["conv2"] == (3, 16, 128)
    assert shapes["conv3"] == (3, 32, 64)
    assert shapes["conv4"] == (3, 64, 32)
    assert shapes["conv5"] == (3, 128, 16)
    assert shapes["conv6"] == (3, 256, 8)
    assert shapes["fc1"] == (3, 100)


def test_num_points_sets_the_output_width():
    model = GrooveCNN(num_points=7)
    assert model(torch.zeros(2, 3, 128)).shape == (2, 14)
    # Only fc2 depends on K: 100 * 14 + 14.
    assert dict(model.layer_table())["fc2"] == 1414


def test_importing_the_model_package_does_not_import_torch():
    code = (
        "import sys, weldgroove.model, weldgroove.model.runtime, weldgroove.model.encoding;"
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
