"""Recorded camera frames: an MCAP file written by ``mini camera record``, played by ``driver = "replay"``."""
