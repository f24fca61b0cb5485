"""The bio-inspired decision-making system: drives, motivations, wellbeing and Q-learning."""
