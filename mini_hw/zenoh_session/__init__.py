"""The one way Mini opens a Zenoh session, for ``mini serve``, its clients and ``mini ros2``.

- :mod:`mini_hw.zenoh_session.endpoints`: endpoints without importing Zenoh; the guard that keeps a
  listener on loopback unless it is TLS (with a Zenoh config holding the certificate) or
  ``--insecure`` says otherwise (``listen_problem``, ``insecure_warning``).
- :mod:`mini_hw.zenoh_session.secret`: the shared secret (Zenoh user ``mini``, the secret as its
  password): random, or in a private secret file.
- :mod:`mini_hw.zenoh_session.session`: ``zenoh_config(listen=..., connect=..., config_file=...,
  secret=...)`` and ``open_session(config, require_secret=...)`` (the listening side's user/password
  dictionary), every Zenoh failure one :class:`~mini_hw.errors.DeviceInitError` line; and
  ``priority(bulk)``, the Zenoh priority of a publication (camera frames below everything else).

It lives in the HAL, not in ``drivers/zenoh``, because the DMS side (``mini ros2``) needs the same
session and may not import drivers; it imports only Zenoh and :mod:`mini_hw.errors`.
"""
