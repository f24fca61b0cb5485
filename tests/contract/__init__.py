"""The fakes run the contract suite shipped in :mod:`mini_hw.testing.contract`, and the suite's
own tests (a driver that breaks the contract fails it)."""
