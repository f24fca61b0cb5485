"""The speaker: espeak-ng text to speech and sound files through the system player."""
