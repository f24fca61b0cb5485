"""The contract suite: what every implementation of a HAL interface must do.

Each ``*Contract`` class holds the tests for one interface. An implementation's test module
subclasses it (``class TestFakeServos(ServosContract)``) and overrides :meth:`make_device` (and the
stimulus hooks of input devices), so fakes and real drivers on emulated transports are held to the
same behaviour.
"""
