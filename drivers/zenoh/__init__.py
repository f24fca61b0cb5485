"""Mini's HAL over the network with Zenoh.

``mini serve`` (:mod:`drivers.zenoh.server`) puts every device of a robot on Zenoh under
``mini/<robot>/...``; the ``zenoh`` driver of every device kind (:mod:`drivers.zenoh.devices`)
reaches them from another process or machine behind the HAL's own interfaces. The key space and
payloads are documented in ``docs/remote.md``. This package imports only ``mini_hw`` and ``zenoh``.
"""
