"""The paper's Table I network: a small 1D CNN that regresses K feature points.

Six Conv1D + BatchNorm + ReLU blocks (8, 16, 32, 64, 128, 256 channels) over a length-128
sequence, max-pooling after blocks 2–6, then Linear 1024 → 100, ReLU, Linear 100 → 2K. For K = 5
and the project's 3-channel input encoding (``encoding.py``: x, z, validity) this has 236,206
parameters, layer by layer as Table I lists them:

======  ============  ======  =================================
layer   output        params  how
======  ============  ======  =================================
conv1   (B, 8, 128)   248     3 → 8, kernel 10, padding (4, 5)
bn1     (B, 8, 128)   16
conv2   (B, 16, 128)  400     8 → 16, kernel 3, padding 1
bn2     (B, 16, 128)  32      then max-pool → (B, 16, 64)
conv3   (B, 32, 64)   1568    kernel 3 from here on
bn3     (B, 32, 64)   64      pool → (B, 32, 32)
conv4   (B, 64, 32)   6208
bn4     (B, 64, 32)   128     pool → (B, 64, 16)
conv5   (B, 128, 16)  24704
bn5     (B, 128, 16)  256     pool → (B, 128, 8)
conv6   (B, 256, 8)   98560
bn6     (B, 256, 8)   512     pool → (B, 256, 4)
fc1     (B, 100)      102500  1024 → 100
fc2     (B, 10)       1010    100 → 2K
======  ============  ======  =================================

The paper fixes only the shapes and the counts: conv1's 248 parameters are 8 biases and
C_in · k · 8 = 240 weights, so C_in · k = 30. Three input channels with kernel 10 (rather than two
with kernel 15) let the encoding keep an explicit validity channel beside x and z.
"""

from __future__ import annotations

import torch
from torch import nn

IN_CHANNELS = 3
"""Input channels the encoding produces (x, z, validity)."""

SEQUENCE_LENGTH = 128
"""Input sequence length (Table I)."""

FIRST_KERNEL = 10
"""conv1 kernel size: C_in · k = 30 gives Table I's 248 parameters."""

WIDTHS = (8, 16, 32, 64, 128, 256)
"""Output channels of the six convolution blocks (Table I)."""

HIDDEN = 100
"""Width of the hidden fully connected layer (Table I)."""


class GrooveCNN(nn.Module):
    """Table I of the paper: encoded profile (B, 3, 128) → K points (B, 2K), normalised units.

    Parameters
    ----------
    num_points : int
        K, the groove type's number of feature points (5 for ``tjoint`` and ``vgroove``).
    in_channels : int
        Channels of the encoded input; 3 (x, z, validity) gives Table I's conv1 with kernel 10.
    first_kernel : int
        Kernel size of conv1.

    Notes
    -----
    The output is ``[x1, z1, x2, z2, …]`` in the encoding's normalised frame; ``encoding.decode``
    maps it to millimetres in the sensor frame.

    Examples
    --------
    >>> model = GrooveCNN(num_points=5)
    >>> sum(p.numel() for p in model.parameters())
    236206
    """

    def __init__(
        self,
        num_points: int = 5,
        in_channels: int = IN_CHANNELS,
        first_kernel: int = FIRST_KERNEL,
    ) -> None:
        super().__init__()
        if num_points < 1:
            raise ValueError(f"num_points must be at least 1, got {num_points}")
        self.num_points = num_points
        self.in_channels = in_channels
        # "same" padding for conv1 written out: an even kernel pads one more on the right, and an
        # explicit pad avoids torch's zero-padded copy and exports to ONNX as a plain Pad + Conv.
        left = (first_kernel - 1) // 2
        self.pad1 = nn.ConstantPad1d((left, first_kernel - 1 - left), 0.0)
        c_in = in_channels
        for i, c_out in enumerate(WIDTHS, start=1):
            kernel, padding = (first_kernel, 0) if i == 1 else (3, 1)
            setattr(self, f"conv{i}", nn.Conv1d(c_in, c_out, kernel, padding=padding))
            setattr(self, f"bn{i}", nn.BatchNorm1d(c_out))
            c_in = c_out
        self.relu = nn.ReLU(inplace=True)
        self.pool = nn.MaxPool1d(2)
        flat = WIDTHS[-1] * (SEQUENCE_LENGTH // 2 ** (len(WIDTHS) - 1))
        self.fc1 = nn.Linear(flat, HIDDEN)
        self.fc2 = nn.Linear(HIDDEN, 2 * num_points)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Map an encoded batch (B, C, 128) to normalised points (B, 2K)."""
        x = self.relu(self.bn1(self.conv1(self.pad1(x))))
        x = self.pool(self.relu(self.bn2(self.conv2(x))))
        x = self.pool(self.relu(self.bn3(self.conv3(x))))
        x = self.pool(self.relu(self.bn4(self.conv4(x))))
        x = self.pool(self.relu(self.bn5(self.conv5(x))))
        x = self.pool(self.relu(self.bn6(self.conv6(x))))
        x = self.relu(self.fc1(torch.flatten(x, 1)))
        return self.fc2(x)

    def layer_table(self) -> list[tuple[str, int]]:
        """Table I's rows that carry parameters: ``[("conv1", 248), ("bn1", 16), …]``."""
        names = [f"{kind}{i}" for i in range(1, len(WIDTHS) + 1) for kind in ("conv", "bn")]
        names += ["fc1", "fc2"]
        return [(n, sum(p.numel() for p in getattr(self, n).parameters())) for n in names]


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters of ``model``."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
