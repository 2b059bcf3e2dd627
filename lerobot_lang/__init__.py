"""lerobot-lang: language-conditioned imitation learning for LeRobot."""
