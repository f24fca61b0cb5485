"""Microphone capture and voice activity detection (webrtcvad, silero-vad ONNX)."""
