"""Telemetry of the decision-making system and its sinks.

- :mod:`dms.telemetry.topics`: the DMS's topics (``/dms/state``, ``/dms/q_update``,
  ``/perception/detections``) and their messages, on the process-wide bus of
  :mod:`mini_hw.telemetry`;
- :mod:`dms.telemetry.foxglove_sink`: the Foxglove SDK's WebSocket server (live view) and MCAP
  writer (recording), fed from the bus (extra ``[telemetry]``);
- :mod:`dms.telemetry.replay`: ``mini replay``, the recorded inputs fed back into the DMS;
- :mod:`dms.telemetry.watch`: the ``rich`` terminal view.
"""
