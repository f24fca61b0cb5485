"""Test tools shipped with mini-hw for driver authors: the contract suite
(:mod:`mini_hw.testing.contract`, needs pytest). Nothing here is imported by the HAL itself."""
