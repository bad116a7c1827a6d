"""The simulated fish: growth model, water (forcing), reference trajectories, rewards, the
cage/tank environment (one transition and the episode end) and disturbed systems. No RL here."""
