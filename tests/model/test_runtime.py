"""Export and inference: ONNX parity with torch, the card's hash check, refused bad files."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from weldgroove import FeatureExtractor

torch = pytest.importorskip("torch")
pytest.importorskip("onnxscript")

from weldgroove.model.card import read_card, sha256_file  # noqa: E402
from weldgroove.model.data import TrainingData  # noqa: E402
from weldgroove.model.encoding import decode, encode  # noqa: E402
from weldgroove.model.export import InferenceGraph, export_run  # noqa: E402
from weldgroove.model.network import GrooveCNN  # noqa: E402
from weldgroove.model.runtime import ModelError, OnnxGrooveModel  # noqa: E402
from weldgroove.model.train import TrainArgs, build_model, load_checkpoint, train  # noqa: E402


@pytest.fixture(scope="module")
def exported(tmp_path_factory, grooves):
    root = tmp_path_factory.mktemp("export")
    p, lab = grooves
    data = TrainingData(p[:200], lab[:200], "vgroove", ("P1", "P2", "P3", "P4", "P5"), {})
    args = TrainArgs(data="synthetic", out=str(root / "run"), epochs=2, batch_size=32, threads=1)
    train(args, data=data, progress=False)
    card = export_run(root / "run", root / "models" / "tiny-v0.onnx", command="pytest")
    return root, card


def test_card_describes_the_model(exported):
    root, card = exported
    onnx_path = root / "models" / "tiny-v0.onnx"
    assert card.name == "tiny-v0" and card.groove_type == "vgroove"
    assert card.onnx_sha256 == sha256_file(onnx_path)
    assert card.input.shape == [None, 3, 128] and card.output.shape == [None, 10]
    assert card.encoding["scale_mm"] == 20.0
    assert card.training["epochs_run"] == 2 and card.training["parameters"] == 236_206
    assert card.graph is not None and "Conv2d of height 1" in card.graph
    assert read_card(onnx_path.with_suffix(".json")) == card


def test_onnx_agrees_with_torch_within_1e4_mm(exported, grooves):
    root, _ = exported
    model = OnnxGrooveModel.load(root / "models" / "tiny-v0.onnx")
    net = build_model(load_checkpoint(root / "run" / "best.pt"))
    profiles = grooves[0][200:400]
    x, frames = encode(profiles, model.encoding)
    with torch.no_grad():
        ref = decode(net(torch.from_numpy(x)).double().numpy(), frames)
    got = model.predict(profiles)
    assert got.shape == (200, 5, 2)
    assert np.abs(got - ref).max() <= 1e-4
    # Batch 1 and a single (M, 2) profile give the same points.
    np.testing.assert_allclose(model.predict(profiles[3]), got[3], atol=1e-5)


def test_inference_graph_is_the_same_function_laid_out_in_2d():
    # Batch norm with non-trivial statistics, so that folding it into the convolutions is tested.
    torch.manual_seed(0)
    net = GrooveCNN(num_points=5)
    for i in range(1, 7):
        bn = getattr(net, f"bn{i}")
        with torch.no_grad():
            bn.running_mean.uniform_(-0.5, 0.5)
            bn.running_var.uniform_(0.5, 2.0)
            bn.weight.uniform_(0.5, 1.5)
            bn.bias.uniform_(-0.2, 0.2)
    net.eval()
    graph = InferenceGraph(net).eval()
    x = torch.randn(16, 3, 128)
    with torch.no_grad():
        np.testing.assert_allclose(graph(x).numpy(), net(x).numpy(), atol=1e-5)
    assert all(c.weight.dim() == 4 and c.weight.shape[2] == 1 for c in graph.convs)


def test_exported_graph_has_2d_convolutions_and_no_batch_norm(exported):
    import onnx

    root, _ = exported
    graph = onnx.load(root / "models" / "tiny-v0.onnx").graph
    ops = [n.op_type for n in graph.node]
    convs = [n for n in graph.node if n.op_type == "Conv"]
    assert len(convs) == 6 and "BatchNormalization" not in ops
    weights = {t.name: t for t in graph.initializer}
    for node in convs:
        # kernel_shape is optional in ONNX (older exporters leave it to the weight's shape)
        attr = next((a for a in node.attribute if a.name == "kernel_shape"), None)
        kernel = list(attr.ints) if attr is not None else list(weights[node.input[1]].dims[2:])
        assert len(kernel) == 2 and kernel[0] == 1


def test_predict_gives_nan_rows_for_empty_profiles(exported, grooves):
    model = OnnxGrooveModel.load(exported[0] / "models" / "tiny-v0.onnx")
    p = grooves[0][:3].copy()
    p[1] = np.nan
    out = model.predict(p)
    assert np.isnan(out[1]).all() and np.isfinite(out[[0, 2]]).all()


def test_inference_does_not_import_torch(exported, grooves):
    path = exported[0] / "models" / "tiny-v0.onnx"
    code = (
        "import sys, numpy as np\n"
        "from weldgroove.model.runtime import OnnxGrooveModel\n"
        f"m = OnnxGrooveModel.load({str(path)!r})\n"
        "p = np.stack([np.linspace(-50, 50, 640), np.full(640, 250.0)], 1)\n"
        "assert m.predict(p).shape == (5, 2)\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def _copy(exported, tmp_path):
    src = exported[0] / "models"
    dst = tmp_path / "m"
    shutil.copytree(src, dst)
    return dst / "tiny-v0.onnx"


def test_corrupted_file_is_refused(exported, tmp_path):
    path = _copy(exported, tmp_path)
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(ModelError, match=r"sha256 .* does not match its card .*corrupted"):
        OnnxGrooveModel.load(path)


def test_mismatched_graph_is_refused_even_with_a_matching_hash(exported, tmp_path):
    path = _copy(exported, tmp_path)
    card_path = path.with_suffix(".json")
    card = json.loads(card_path.read_text())
    # The hash pins the ONNX file, not the card: a card that promises another input length.
    card["encoding"]["length"] = 64
    card["input"]["shape"] = [None, 3, 64]
    card_path.write_text(json.dumps(card))
    with pytest.raises(ModelError, match=r"graph input .* does not match the card"):
        OnnxGrooveModel.load(path)
    card["encoding"]["length"] = 128
    card["input"]["shape"] = [None, 3, 128]
    card["point_names"] = ["P1", "P2", "P3", "P4"]
    card_path.write_text(json.dumps(card))
    with pytest.raises(ModelError, match="4 points, groove type 'vgroove' has 5"):
        OnnxGrooveModel.load(path)
    card["point_names"] = ["P1", "P2", "P3", "P4", "P6"]
    card_path.write_text(json.dumps(card))
    with pytest.raises(ModelError, match=r"point names .* are not groove type 'vgroove'"):
        OnnxGrooveModel.load(path)
    with pytest.raises(ModelError, match="point names"):
        FeatureExtractor.pretrained(str(path))
    with pytest.raises(ValueError, match="intra_op_threads"):
        OnnxGrooveModel.load("tjoint-v1", intra_op_threads=-1)


def test_bad_or_missing_cards_are_refused(exported, tmp_path):
    path = _copy(exported, tmp_path)
    card_path = path.with_suffix(".json")
    card = json.loads(card_path.read_text())
    card_path.write_text(json.dumps({**card, "groove_type": "fillet"}))
    with pytest.raises(ModelError, match="unknown groove type 'fillet'"):
        OnnxGrooveModel.load(path)
    card_path.write_text("{not json")
    with pytest.raises(ModelError, match="not a valid model card"):
        OnnxGrooveModel.load(path)
    card_path.unlink()
    with pytest.raises(ModelError, match="no model card"):
        OnnxGrooveModel.load(path)
    with pytest.raises(ModelError, match=r"no model file .*shipped models"):
        OnnxGrooveModel.load("no-such-model-v9")


def test_model_info_cli_verifies_and_reports(exported, tmp_path):
    from typer.testing import CliRunner

    from weldgroove.cli import app

    path = exported[0] / "models" / "tiny-v0.onnx"
    res = CliRunner().invoke(app, ["model-info", str(path)])
    assert res.exit_code == 0, res.output
    assert "tiny-v0" in res.output and "vgroove" in res.output
    bad = _copy(exported, tmp_path)
    bad.write_bytes(bad.read_bytes()[:-10])
    res = CliRunner().invoke(app, ["model-info", str(bad)])
    assert res.exit_code == 2
    assert "sha256" in res.output


def test_inference_commands_need_no_torch(tmp_path):
    """model-info runs on onnxruntime alone; train and export without the train extra say what to
    install in one line (exit 2), not a traceback."""
    import subprocess
    import sys

    block = "import sys; sys.modules['torch'] = None; from weldgroove.cli import main; main()"

    def run(*args):
        return subprocess.run(
            [sys.executable, "-c", block, *args], capture_output=True, text=True, timeout=300
        )

    res = run("model-info", "tjoint-v1")
    assert res.returncode == 0, res.stderr
    assert "403 behind the weights over 13 runs" in res.stdout and "0.457" in res.stdout
    for args in (
        ["train", "--data", "x.h5", "--out", str(tmp_path / "r"), "--epochs", "1"],
        ["export", str(tmp_path), "--out", str(tmp_path / "m.onnx")],
    ):
        res = run(*args)
        assert res.returncode == 2, res.stderr
        assert "torch not installed" in res.stderr and "weldgroove[train]" in res.stderr
        assert "Traceback" not in res.stderr and not (tmp_path / "r").exists()
