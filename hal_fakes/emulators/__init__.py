"""Emulators of Mini's boards and devices, speaking the real protocols on virtual transports."""
