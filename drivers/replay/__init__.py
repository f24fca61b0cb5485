"""Replay drivers: devices that play back MCAP recordings.

- ``camera.replay``: frames of a recording (``mini camera record``, or ``--record`` with camera
  frames) played back as the camera (:mod:`drivers.replay.camera`);
- ``touch.replay``, ``voice.replay`` and ``tablet.replay``: the input events of a ``--record``
  telemetry recording, each delivered at the clock time the loop polled it in the recording, so a
  loop ticked at the recorded times sees exactly the recorded inputs (``mini replay``;
  :mod:`drivers.replay.events`). They take one parameter, ``file``: the recording.
"""
