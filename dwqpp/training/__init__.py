"""Training machinery shared by the recipes: config and presets, env/agent assembly, the PPO loop, checkpoints."""
