"""4D Systems serial displays (Goldelox, Picaso): command sets as data, one display per port, and
the ``"goldelox"`` eyes driver that drives Mini's two uOLED-128 screens."""
