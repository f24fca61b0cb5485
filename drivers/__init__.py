"""Real device drivers for Mini (serial, CAN, audio, OS). Each is imported only when a config asks for it."""
