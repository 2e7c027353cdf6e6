"""Shipped pretrained models (ONNX + model card JSON)."""
