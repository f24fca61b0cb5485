"""The robot's service process: ``mini run`` under systemd.

- :mod:`dms.service.notify`: the sd_notify protocol (READY, WATCHDOG, STOPPING).
- :mod:`dms.service.logs`: journald-friendly logging with the robot's elapsed time.
- :mod:`dms.service.locks`: one service per database and per serial port.
- :mod:`dms.service.stop`: signals, and the safe stop every way out goes through.
- :mod:`dms.service.runner`: the decision loop as a supervised service.
- :mod:`dms.service.cli`: ``mini run`` and ``mini service install``.
"""
