"""Dynamixel servos (ROBOTIS): Protocol 2.0 and 1.0 packets, control tables as data, the bus, the driver.

Registered as the ``"dynamixel"`` servos driver: ``[servos] driver = "dynamixel"``.
"""
